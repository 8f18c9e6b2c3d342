# cmake -DSRC=viewer.html -DDST=copy -P embed_viewer.cmake: DST becomes a copy of SRC, or empty when
# SRC does not exist (the web bundle was not built); rewritten only when its content changes, so the
# embedding object is recompiled only then.
if(EXISTS "${SRC}")
  file(COPY_FILE "${SRC}" "${DST}" ONLY_IF_DIFFERENT)
else()
  set(size 1)
  if(EXISTS "${DST}")
    file(SIZE "${DST}" size)
  endif()
  if(NOT size EQUAL 0)
    file(WRITE "${DST}" "")
  endif()
endif()
