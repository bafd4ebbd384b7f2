# Tests for experiments/ (the paper report).
qcar_add_test(test_paper SOURCES test_paper.cc LIBS qcar_paper)
