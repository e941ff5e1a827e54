# DLSD_SANITIZE="address;undefined" instruments every target of the project.
if(DLSD_SANITIZE)
  string(REPLACE ";" "," _dlsd_san "${DLSD_SANITIZE}")
  add_compile_options(-fsanitize=${_dlsd_san} -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=${_dlsd_san})
endif()
