# Reproducible studies. The paper report (`qcar paper`) is a library linked
# into the qcar binary; it may use both fit/ and sim/.
add_subdirectory(paper)
add_subdirectory(benchmarks)
