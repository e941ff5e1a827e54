dlsd_add_test(lsd_oracle SOURCES test_oracle.cpp LIBS dlsd_lsd dlsd_io opencv_imgcodecs LABELS lsd)
dlsd_add_test(lsd_cli SOURCES test_cli.cpp LIBS dlsd_io opencv_imgcodecs LABELS lsd)
add_dependencies(lsd_cli deeplsd)
