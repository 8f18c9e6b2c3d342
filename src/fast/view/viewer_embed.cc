// The bundled viewer page (web/, ${CMAKE_BINARY_DIR}/web/viewer.html), copied by the build into
// FAST_VIEWER_HTML_PATH (empty when it was not built) and embedded here byte for byte.
#ifndef FAST_VIEWER_HTML_PATH
#error "FAST_VIEWER_HTML_PATH must name the copy of viewer.html"
#endif

__asm__(
    ".pushsection .rodata\n"
    ".global fast_viewer_html_begin\n"
    "fast_viewer_html_begin:\n"
    ".incbin \"" FAST_VIEWER_HTML_PATH
    "\"\n"
    ".global fast_viewer_html_end\n"
    "fast_viewer_html_end:\n"
    ".byte 0\n"
    ".popsection\n");
