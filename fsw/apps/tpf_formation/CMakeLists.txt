# tpf_formation: the TPF-I five-spacecraft formation flight software, C11, against the
# HAL and the tpf register map only (fsw/CMakeLists.txt, fsw_app).
fsw_app(tpf_formation SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/tpf_formation.c ${CMAKE_CURRENT_SOURCE_DIR}/tf_gnc.c
        INTERFACES tpf)
# fsw_app puts <this dir>/apps on the path; fsw_app.h is in fsw/apps, our headers here.
get_filename_component(_tf_apps ${CMAKE_CURRENT_SOURCE_DIR} DIRECTORY)
target_include_directories(fsw_app_tpf_formation PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${_tf_apps})
target_include_directories(tpf_formation PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${_tf_apps})
# libm (cos, atan2, sqrt) for the standalone program and the library's users.
target_link_libraries(fsw_app_tpf_formation PUBLIC m)
target_link_libraries(tpf_formation PRIVATE m)
