# The minimiser on problems with known optima, through its public interface only.
recap_add_test(optimization_test SOURCES minimize_test.cc LIBS recap::optimization)
