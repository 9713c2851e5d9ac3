"""synth: certified gain synthesis for observer-based leader-following consensus."""
__version__ = "0.1.0"
