# dlsd_lsd: Line Segment Detector (classic and external-gradient modes). No Vulkan, no OpenCV.
add_library(dlsd_lsd STATIC lsd.cpp gaussian.cpp gradient.cpp region.cpp nfa.cpp)
target_include_directories(dlsd_lsd PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dlsd_lsd PUBLIC dlsd_core PRIVATE Threads::Threads)
dlsd_enable_warnings(dlsd_lsd)
