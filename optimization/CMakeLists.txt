# recap::optimization: box-bounded minimisation with optional constraints behind one
# interface (include/recap/optimization/minimize.h), NLopt and Ipopt as back-ends. It knows
# nothing of robots: the planner's tuning builds the objective. NLopt and Ipopt stay private
# dependencies: none of their headers appears in the public interface.
add_library(recap_optimization
  src/minimize.cc
  src/nlopt_backend.cc
  src/ipopt_backend.cc)
add_library(recap::optimization ALIAS recap_optimization)
target_include_directories(recap_optimization
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_features(recap_optimization PUBLIC cxx_std_20)
target_link_libraries(recap_optimization
  PRIVATE fmt::fmt ${RECAP_NLOPT_TARGET} PkgConfig::IPOPT)
