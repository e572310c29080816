"""PostureSolver: statics + force sharing + activations for one posture or N, for every model."""
