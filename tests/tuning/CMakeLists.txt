# recap::tuning in-process: the objective, tuning over a study (common random numbers, the
# study's mean at grid points, thread counts), the --spread shorthand, the output files.
recap_add_test(tuning_test SOURCES tuning_test.cc LIBS recap::tuning)
