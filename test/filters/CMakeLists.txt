locus_add_test(test_irls_outlier_removal SOURCES test_irls_outlier_removal.cpp
               DEPENDS locus::filters locus::synth locus::io LABELS filters)
locus_add_test(test_normal_driven_denoising SOURCES test_normal_driven_denoising.cpp
               DEPENDS locus::filters locus::synth LABELS filters)
