fast_layer(dynamics SOURCES model.cc multibody.cc aba.cc rnea.cc DEPS FAST::math)

fast_test(dynamics_test SOURCES model_test.cc consistency_test.cc kinematics_test.cc
          DEPS FAST::dynamics_testing)
fast_test(dynamics_alloc_test SOURCES alloc_test.cc DEPS FAST::dynamics_testing FAST::alloc_counter)
