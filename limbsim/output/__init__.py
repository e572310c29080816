"""Output files written safely, and the checksums of parts read back."""
