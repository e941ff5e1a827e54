# dlsd_refine: vanishing points and DF/AF line refinement (docs/refine.md, facts section 7).
# Eigen + Ceres + Threads only: no Vulkan, no network, no OpenCV in the library itself.
add_library(dlsd_refine STATIC fields.cpp costs.cpp vp.cpp refine.cpp df_fit.cpp grad_fit.cpp extend.cpp)
target_include_directories(dlsd_refine PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dlsd_refine PUBLIC dlsd_core Ceres::ceres Eigen3::Eigen PRIVATE Threads::Threads)
# The CLI orients the AF with the shared dlsd_fields (image gradient); the library itself does not use it.
target_link_libraries(dlsd_refine INTERFACE dlsd_fields)
dlsd_enable_warnings(dlsd_refine)
