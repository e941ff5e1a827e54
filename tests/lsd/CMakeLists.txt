dlsd_add_test(lsd_oracle SOURCES test_oracle.cpp LIBS dlsd_lsd dlsd_io opencv_imgcodecs LABELS lsd)
dlsd_add_test(lsd_cli SOURCES test_cli.cpp LIBS dlsd_io LABELS lsd)
add_dependencies(lsd_cli deeplsd)
# The same oracle on the strict-IEEE build (what CPUs without FMA run).
add_test(NAME lsd_oracle_generic COMMAND lsd_oracle --gtest_color=no)
set_tests_properties(lsd_oracle_generic PROPERTIES LABELS lsd TIMEOUT 900 ENVIRONMENT "DLSD_LSD_NO_FMA=1")
dlsd_add_test(lsd_synthetic SOURCES test_synthetic.cpp LIBS dlsd_lsd LABELS lsd)
dlsd_add_test(lsd_float_field SOURCES test_float_field.cpp LIBS dlsd_lsd LABELS lsd)
