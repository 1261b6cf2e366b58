"""The ``brake-mol`` command line (:mod:`.main`; scene and value inputs: :mod:`.inputs`)."""

from brake_mol.cli.main import main

__all__ = ["main"]
