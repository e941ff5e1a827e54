dlsd_add_test(test_net_weights SOURCES test_weights.cpp LIBS dlsd_net LABELS net)
dlsd_add_test(test_net_reference SOURCES test_reference.cpp LIBS dlsd_net nlohmann_json::nlohmann_json LABELS net)
dlsd_add_test(test_net_checkpoint SOURCES test_torch_checkpoint.cpp LIBS dlsd_net nlohmann_json::nlohmann_json LABELS net)
# The fuzz test drives the internal unpickler and ZIP reader directly.
target_include_directories(test_net_checkpoint PRIVATE ${PROJECT_SOURCE_DIR}/src/net)
dlsd_add_test(test_net_checkpoint_slow SOURCES test_torch_checkpoint_slow.cpp LIBS dlsd_net LABELS net slow)
# Runs build/deeplsd when it exists (skipped otherwise; no build dependency on the whole CLI).
dlsd_add_test(test_net_cli_convert SOURCES test_cli_convert.cpp LIBS dlsd_net LABELS net)
# Fuzzing driver (not a test): see the comment at the top of fuzz_net_parsers.cpp.
add_executable(fuzz_net_parsers fuzz_net_parsers.cpp)
target_link_libraries(fuzz_net_parsers PRIVATE dlsd_net)
target_include_directories(fuzz_net_parsers PRIVATE ${PROJECT_SOURCE_DIR}/src/net)
dlsd_enable_warnings(fuzz_net_parsers)

# A short fuzzing run as a labelled test (issue 11): 3000 random mutations of the committed
# checkpoints through every parser; any crash or non-dlsd::Error exception fails it.
add_test(NAME fuzz_net_parsers_short
  COMMAND fuzz_net_parsers --mutate 3000 1
    ${PROJECT_SOURCE_DIR}/tests/fixtures/net/ckpt_micro.tar
    ${PROJECT_SOURCE_DIR}/tests/fixtures/net/ckpt_module_prefix.tar
    ${PROJECT_SOURCE_DIR}/tests/fixtures/net/ckpt_legacy_fp16.pt
    ${PROJECT_SOURCE_DIR}/tests/fixtures/net/micro_fp16.dlsd)
set_tests_properties(fuzz_net_parsers_short PROPERTIES LABELS "net;fuzz" TIMEOUT 300)
