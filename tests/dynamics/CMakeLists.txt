recap_add_test(dynamics_test
  SOURCES kinematics_test.cc inertia_test.cc contact_test.cc generalized_jacobian_test.cc
          jet_test.cc spd_solve_test.cc
  LIBS recap::dynamics recap::common Ceres::ceres)
# Its own binary: the counting allocator replaces malloc for the whole process.
recap_add_test(dynamics_no_allocation_test SOURCES no_allocation_test.cc
               LIBS recap::dynamics recap_test_allocation_counter)
