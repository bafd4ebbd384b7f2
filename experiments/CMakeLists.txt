# Reproducible studies. The paper report (`qcar paper`) is a library linked
# into the qcar binary; it may use both fit/ and sim/.
add_subdirectory(paper)

# The README's example data, installed into PREFIX/share/qcar/examples: the
# spring rig record (qcar fit) and the Labcontrol MR damper record (the
# Python example's qcar.identify), each with its SOURCE.md.
install(FILES examples/spring_rig.csv examples/SOURCE.md DESTINATION share/qcar/examples)
install(FILES identify/data/mr_damper_labcontrol/data_simulation_4.1_MRdamper.csv
              identify/data/mr_damper_labcontrol/SOURCE.md
        DESTINATION share/qcar/examples/mr_damper_labcontrol)
add_subdirectory(benchmarks)
add_subdirectory(rig)
