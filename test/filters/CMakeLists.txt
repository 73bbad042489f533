locus_add_test(test_irls_outlier_removal SOURCES test_irls_outlier_removal.cpp
               DEPENDS locus::filters locus::synth locus::io locus_test_support
               LABELS filters)
locus_add_test(test_normal_driven_denoising SOURCES test_normal_driven_denoising.cpp
               DEPENDS locus::filters locus::synth locus_test_support
               LABELS filters)
