"""Model packages: what a model brings beyond its MJCF (the paper's arm)."""
