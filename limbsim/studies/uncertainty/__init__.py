"""Monte Carlo over a model's parameters: 5/50/95 % bands."""
