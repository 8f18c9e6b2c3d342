fast_layer(integrate SOURCES integrator_state.cc fixed_step.cc cvode.cc multibody_system.cc
           DEPS FAST::dynamics SUNDIALS::cvode SUNDIALS::nvecserial SUNDIALS::sunlinsoldense
                SUNDIALS::sunmatrixdense SUNDIALS::sunnonlinsolfixedpoint fmt::fmt)
# Conservation.*: 100 simulated seconds at 1 ms (7 s here, 4 min under ASan): the dev stage only.
fast_test(integrate_test SOURCES integrate_test.cc conservation_test.cc checkpoint_test.cc DEPS FAST::integrate FAST::dynamics_testing
          SLOW_CASES "^Conservation\\.")
