# LibTorch from an installed PyTorch wheel, without a CUDA toolkit.
#
# The wheel's own TorchConfig.cmake refuses to configure when the wheel has
# CUDA compiled in but no nvcc is installed (its Caffe2 config enables the
# CUDA language). The wheel itself is complete: headers, libtorch*.so and,
# through the nvidia-* wheels beside it, the CUDA runtime, cuBLAS, cuDNN and
# NCCL libraries and headers. This module describes it as one imported
# `torch` target with the same interface TorchConfig gives:
#   - include dirs: include/, include/torch/csrc/api/include, and the CUDA and
#     NCCL headers of the nvidia wheels (so CUDA-only code paths such as
#     ProcessGroupNCCL compile here);
#   - compile definitions of torch_cpu and torch_cuda (USE_DISTRIBUTED,
#     USE_C10D_GLOO, USE_C10D_NCCL, ...);
#   - libtorch_cuda linked --no-as-needed, so the CUDA backend registers at
#     load time even though no symbol of it is referenced.
# The CUDA libraries are found at link and run time through the wheel's own
# RUNPATH ($ORIGIN/../../nvidia/...). Gloo's headers are not in the wheel:
# Debian's libgloo-dev supplies them (ProcessGroupGloo.hpp only needs
# declarations from them).
#
#   sensvla_torch_from_wheel(<python>)  sets Torch_VERSION, Torch_DIR,
#                                       SENSVLA_TORCH_CUDA (ON/OFF)

function(sensvla_torch_from_wheel python)
  execute_process(
    COMMAND ${python} -c "import os, torch; print(os.path.dirname(torch.__file__)); print(torch.__version__.split('+')[0]); print(torch.version.cuda or '')"
    OUTPUT_VARIABLE out RESULT_VARIABLE rc ERROR_VARIABLE err OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "SENSVLA_PYTHON=${python}: cannot import torch: ${err}")
  endif()
  string(REPLACE "\n" ";" out "${out}")
  list(GET out 0 root)
  list(GET out 1 version)
  list(LENGTH out n)
  set(cuda "")
  if(n GREATER 2)
    list(GET out 2 cuda)
  endif()
  get_filename_component(site "${root}" DIRECTORY)
  # The compiler sees the wheel through a link in the build tree, so the
  # header paths are under ccache's base directory (the source tree) and
  # compile to the same hash whichever environment (requirements hash)
  # holds the same torch: a new pin elsewhere keeps the cache warm.
  set(alias "${CMAKE_BINARY_DIR}/torch-site")
  file(CREATE_LINK "${site}" "${alias}" SYMBOLIC)
  set(headers "${alias}/torch")

  set(libs)
  foreach(name torch torch_cpu c10)
    set(lib "${root}/lib/lib${name}.so")
    if(NOT EXISTS "${lib}")
      message(FATAL_ERROR "LibTorch wheel at ${root}: ${lib} missing")
    endif()
    list(APPEND libs "${lib}")
  endforeach()
  set(includes "${headers}/include" "${headers}/include/torch/csrc/api/include")
  set(defs USE_DISTRIBUTED USE_C10D_GLOO USE_RPC USE_TENSORPIPE)
  set(has_cuda OFF)
  if(cuda AND EXISTS "${root}/lib/libtorch_cuda.so")
    set(has_cuda ON)
    # libtorch_cuda registers the CUDA backend from its static initialisers.
    list(APPEND libs "-Wl,--no-as-needed,${root}/lib/libtorch_cuda.so" "${root}/lib/libc10_cuda.so" "-Wl,--as-needed")
    file(GLOB cuda_includes LIST_DIRECTORIES true "${alias}/nvidia/cu*/include" "${alias}/nvidia/cuda_runtime/include")
    file(GLOB nccl_includes LIST_DIRECTORIES true "${alias}/nvidia/nccl/include")
    list(APPEND includes ${cuda_includes})
    if(nccl_includes)
      list(APPEND includes ${nccl_includes})
      list(APPEND defs USE_C10D_NCCL)
    endif()
  endif()

  add_library(torch INTERFACE IMPORTED GLOBAL)
  # libtorch.so exports its own copies of std::filesystem (remove_all, ...),
  # and a library listed before libstdc++ wins the dynamic symbol lookup:
  # the program's std::filesystem::remove_all then runs libtorch's copy,
  # which jumps through a null pointer. Naming libstdc++ first in the
  # program's DT_NEEDED list (link options precede the objects) makes the
  # real one win, for the program and for libtorch alike.
  set_target_properties(torch PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${includes}"
    INTERFACE_COMPILE_DEFINITIONS "${defs}"
    INTERFACE_LINK_OPTIONS "-Wl,--push-state,--no-as-needed,-lstdc++,--pop-state"
    INTERFACE_LINK_LIBRARIES "${libs}")
  # Executables find libtorch*.so through this RUNPATH, the CUDA libraries
  # through libtorch's own.
  set(CMAKE_BUILD_RPATH "${root}/lib" PARENT_SCOPE)
  set(Torch_VERSION "${version}" PARENT_SCOPE)
  set(Torch_DIR "${root} (PyTorch wheel)" PARENT_SCOPE)
  set(SENSVLA_TORCH_CUDA ${has_cuda} PARENT_SCOPE)
  set(TORCH_INSTALL_PREFIX "${root}" PARENT_SCOPE)
endfunction()
