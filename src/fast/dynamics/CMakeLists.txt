fast_layer(dynamics SOURCES model.cc multibody.cc aba.cc rnea.cc DEPS FAST::math)

# Random trees and chains for tests and benchmarks.
add_library(fast_dynamics_testing test_models.cc)
add_library(FAST::dynamics_testing ALIAS fast_dynamics_testing)
target_link_libraries(fast_dynamics_testing PUBLIC FAST::dynamics PRIVATE fast_warnings)

fast_test(dynamics_test SOURCES model_test.cc consistency_test.cc kinematics_test.cc
          DEPS FAST::dynamics_testing)
fast_test(dynamics_alloc_test SOURCES alloc_test.cc DEPS FAST::dynamics_testing FAST::alloc_counter)
