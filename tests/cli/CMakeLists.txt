dlsd_add_test(test_cli_batch SOURCES test_batch.cpp ${PROJECT_SOURCE_DIR}/apps/cli/batch.cpp LABELS cli)
target_include_directories(test_cli_batch PRIVATE ${PROJECT_SOURCE_DIR}/apps/cli)
