"""Muscle curves: the protocol every provider follows and MuJoCo's own curves."""
