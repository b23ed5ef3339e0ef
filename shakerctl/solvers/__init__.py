"""The solvers of the shaker's equations: the equations of motion built from the network, the exact
frequency-domain steady state, shooting and its compiled kernels, and the reference simulator."""
