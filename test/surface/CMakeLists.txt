# Tests of the surface module, one file per class (test_<class>.cpp), added with
# locus_add_test(... DEPENDS locus::surface locus::synth locus_test_support
# LABELS surface); locus_test_support.h (test/support) holds the shared helpers.
