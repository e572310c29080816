"""Statics: the one engine (engine.StaticsEngine), its result and sign conventions, joint reactions."""
