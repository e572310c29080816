"""Maps over hand positions: strength, effort, endurance, capability, joint load."""
