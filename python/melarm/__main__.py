"""``python -m melarm ...``: the ``melarm`` command line (see
:mod:`melarm._cli`)."""

from melarm._cli import main

main()
