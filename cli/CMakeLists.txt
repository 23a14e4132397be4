# The `recap` executable (build/cli/recap). Every cli/*_command.cc is one subcommand: adding
# a file here needs no edit to this list (see commands.h for the two other lines to add).
file(GLOB recap_command_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_command.cc)
add_executable(recap main.cc ${recap_command_sources})
set_target_properties(recap PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/cli)
target_include_directories(recap PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})

# Link every library layer that exists so far, top first. With MPI, the real MPI goes before
# Ipopt, whose sequential MUMPS exports fake MPI_Init/MPI_Finalize (DEPENDENCIES.md, pitfall 5).
set(recap_layers)
if(RECAP_WITH_MPI AND TARGET recap::studies AND TARGET MPI::MPI_CXX)
  list(APPEND recap_layers MPI::MPI_CXX)
endif()
foreach(layer reports tuning studies estimation planner optimization integrators dynamics common)
  if(TARGET recap::${layer})
    list(APPEND recap_layers recap::${layer})
  endif()
endforeach()
target_link_libraries(recap PRIVATE ${recap_layers} CLI11::CLI11 fmt::fmt)

target_compile_definitions(recap PRIVATE
  RECAP_BUILD_TYPE="$<CONFIG>"
  RECAP_PGO_MODE="${RECAP_PGO}"
  RECAP_CXX_COMPILER_ID="${CMAKE_CXX_COMPILER_ID}"
  RECAP_CXX_COMPILER_VERSION="${CMAKE_CXX_COMPILER_VERSION}")
