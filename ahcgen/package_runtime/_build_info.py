"""Placeholder of the generated ``_build_info.py`` (templates/_build_info.py.jinja), so that
the static modules of this folder import in place; never copied into a package."""
NAME = "robot"
#: C sources compiled into the library (main.c is the stand-alone example, not part of it)
SOURCES = ()
