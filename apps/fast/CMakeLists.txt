add_executable(fast main.cc demo_dynamics.cc server_command.cc run_command.cc fsw_command.cc view_command.cc)
target_link_libraries(fast PRIVATE FAST::integrate FAST::hydra FAST::run FAST::view fsw_registry CLI11::CLI11 fmt::fmt fast_warnings)
