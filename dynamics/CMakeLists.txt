# recap::dynamics: the planar free-floating chaser, the disc target and their contact.
# Header templates (any scalar: double, ceres::Jet) plus the model's non-template parts.
add_library(recap_dynamics src/model.cc)
add_library(recap::dynamics ALIAS recap_dynamics)
target_include_directories(recap_dynamics PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(recap_dynamics PUBLIC Eigen3::Eigen PRIVATE recap::common)
