add_executable(fast main.cc demo_dynamics.cc)
target_link_libraries(fast PRIVATE FAST::integrate CLI11::CLI11 fmt::fmt fast_warnings)
