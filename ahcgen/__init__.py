"""ahcgen: adaptive hybrid control code generator."""
__version__ = "0.1.0"
