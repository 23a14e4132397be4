recap_add_test(dynamics_test
  SOURCES kinematics_test.cc inertia_test.cc contact_test.cc generalized_jacobian_test.cc
          jet_test.cc
  LIBS recap::dynamics Ceres::ceres)
# Its own binary: it replaces the global operator new to count allocations.
recap_add_test(dynamics_no_allocation_test SOURCES no_allocation_test.cc LIBS recap::dynamics)
