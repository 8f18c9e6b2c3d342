fast_layer(devices SOURCES random.cc device.cc allan.cc inertial.cc actuators.cc DEPS FAST::integrate fmt::fmt)
fast_test(devices_test SOURCES random_test.cc inertial_test.cc actuators_test.cc
          DEPS FAST::devices FAST::dynamics_testing)
