dlsd_add_test(test_cli_batch SOURCES test_batch.cpp ${PROJECT_SOURCE_DIR}/apps/cli/batch.cpp LABELS cli)
target_include_directories(test_cli_batch PRIVATE ${PROJECT_SOURCE_DIR}/apps/cli)
# The command line's input/output rules (issue 21, README "Reliability"), through the binary.
if(TARGET deeplsd)
  dlsd_add_test(test_cli_rules SOURCES test_cli_rules.cpp
    LIBS dlsd_io dlsd_net opencv_core nlohmann_json::nlohmann_json LABELS cli)
  add_dependencies(test_cli_rules deeplsd)
endif()
