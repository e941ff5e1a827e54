add_library(dlsd_runtime INTERFACE)
