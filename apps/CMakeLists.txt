add_subdirectory(fast)
