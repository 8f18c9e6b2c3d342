fast_layer(devices SOURCES random.cc faults.cc device_state.cc device.cc allan.cc inertial.cc actuators.cc star_tracker.cc
           relative.cc telemetry.cc
           DEPS FAST::integrate fmt::fmt)
fast_test(devices_test SOURCES random_test.cc inertial_test.cc actuators_test.cc faults_test.cc checkpoint_test.cc
          star_tracker_test.cc relative_test.cc error_key_test.cc
          DEPS FAST::devices FAST::dynamics_testing)
fast_test(devices_alloc_test SOURCES alloc_test.cc DEPS FAST::devices FAST::dynamics_testing FAST::alloc_counter)
