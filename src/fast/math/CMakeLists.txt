fast_layer(math SOURCES rotation.cc DEPS FAST::core Eigen3::Eigen)
fast_test(math_test SOURCES spatial_test.cc rotation_test.cc DEPS FAST::math)
