# DLSD_SANITIZE="address;undefined" instruments every target of the project.
if(DLSD_SANITIZE)
  string(REPLACE ";" "," _dlsd_san "${DLSD_SANITIZE}")
  add_compile_options(-fsanitize=${_dlsd_san} -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=${_dlsd_san})
  # Eigen stops trusting malloc's 16-byte alignment under ASan (__SANITIZE_ADDRESS__) and frees
  # with its handmade aligned free; matrices allocated inside the uninstrumented system Ceres
  # (plain malloc) and freed in our code then trip a heap-buffer-overflow (seen in
  # ceres::GradientChecker::ProbeResults). ASan's malloc is 16-byte aligned on x86-64, so keep
  # Eigen's normal (non-sanitizer) allocation ABI.
  if(DLSD_SANITIZE MATCHES "address")
    add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
  endif()
endif()
