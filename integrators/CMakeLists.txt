# recap::integrators: CVODE BDF, ARKODE ERK and a fixed-step RK4 reference behind one interface
# (include/recap/integrators/integrator.h). SUNDIALS stays a private dependency: no SUNDIALS
# header appears in the public interface.
add_library(recap_integrators
  src/arkode_erk_integrator.cc
  src/common.cc
  src/compiled_sundials_ops.cc
  src/cvode_integrator.cc
  src/integrator.cc
  src/rk4_integrator.cc
  src/small_dense_solver.cc
  src/sundials_integrator.cc
  src/sundials_support.cc)
add_library(recap::integrators ALIAS recap_integrators)

target_include_directories(recap_integrators
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_features(recap_integrators PUBLIC cxx_std_20)
target_link_libraries(recap_integrators
  PUBLIC Eigen3::Eigen
  PRIVATE SUNDIALS::cvodes SUNDIALS::arkode SUNDIALS::nvecserial
          SUNDIALS::sunmatrixdense SUNDIALS::sunlinsoldense ${CMAKE_DL_LIBS})
# Where scripts/build-sundials puts its build, so that SundialsLibrary() can say which one runs.
target_compile_definitions(recap_integrators PRIVATE
  RECAP_SUNDIALS_OPTIMISED_PREFIX="${RECAP_SUNDIALS_PREFIX}")
