# Tests of modules/render (pictures through VTK off screen; Xvfb is started
# when there is no display).
locus_add_test(test_render SOURCES test_render.cpp
               DEPENDS locus::render locus::synth locus_test_support VTK::IOImage
               LABELS render)
