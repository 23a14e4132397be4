# The Python module `recap` (docs/python.md): build/python/recap.cpython-*.so, built when the
# top-level CMakeLists.txt found Debian's python3 with pybind11 and numpy (RECAP_WITH_PYTHON).
# It is the top layer beside cli/: it links every library and turns Python arguments into
# their option structs, as the CLI turns flags into them.
pybind11_add_module(recap_python MODULE NO_EXTRAS
  module.cc
  scenario_bindings.cc
  run_bindings.cc
  convert.cc)
set_target_properties(recap_python PROPERTIES
  OUTPUT_NAME recap
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
target_include_directories(recap_python PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})

# Every library layer, top first; the real MPI (studies links it) before Ipopt, whose
# sequential MUMPS exports fake MPI symbols (DEPENDENCIES.md, pitfall 5), as in cli/.
set(recap_python_layers)
if(RECAP_WITH_MPI AND TARGET MPI::MPI_CXX)
  list(APPEND recap_python_layers MPI::MPI_CXX)
endif()
foreach(layer reports tuning studies estimation planner optimization integrators dynamics common)
  if(TARGET recap::${layer})
    list(APPEND recap_python_layers recap::${layer})
  endif()
endforeach()
target_link_libraries(recap_python PRIVATE ${recap_python_layers} fmt::fmt Threads::Threads)
# The installed module keeps the run path to the optimised SUNDIALS of scripts/build-sundials
# (outside the system's library directories; CMake counts it as inside the project).
if(RECAP_SUNDIALS_LIBDIR)
  set_property(TARGET recap_python APPEND PROPERTY INSTALL_RPATH "${RECAP_SUNDIALS_LIBDIR}")
endif()

# `cmake --install build --component python` puts the module where Debian's python3 looks
# (/usr/local/lib/python3.X/dist-packages under the default prefix); docs/python.md.
set(RECAP_PYTHON_INSTALL_DIR
  "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages"
  CACHE STRING "Where `cmake --install --component python` puts the module (under the prefix)")
install(TARGETS recap_python LIBRARY DESTINATION ${RECAP_PYTHON_INSTALL_DIR}
        COMPONENT python)
