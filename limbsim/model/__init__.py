"""Model loading: every source (the paper's arm by name, an MJCF, an MjSpec, an MjModel, MyoSuite) into one Model."""
