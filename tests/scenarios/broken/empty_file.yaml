# expect: FILE:1:1: the file is empty (expected a mapping)
# Broken in one way: a file with nothing but comments.
