"""A batch study: postures x loads x objectives -> a labelled table on disk."""
