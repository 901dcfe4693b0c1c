"""The ``melarm`` console script: the Rust command line of melarm-sim, run
through the extension so that ``melarm transfer ...`` (after ``pip install``)
and ``cargo run --release -p melarm-cli -- transfer ...`` behave the same:
the same options, output, files and exit codes (0 success, 1 a transfer
that ran and failed, 2 input refused, 3 other errors)."""

from __future__ import annotations

import signal
import sys

from melarm import _melarm

__all__ = ["main"]


def main(argv: list[str] | None = None) -> None:
    """Run ``melarm`` on ``argv`` (default ``sys.argv[1:]``) and exit with
    its code."""
    args = sys.argv[1:] if argv is None else list(argv)
    # Ctrl-C stops the process at once, as it stops the Rust binary (Python's
    # handler would only raise KeyboardInterrupt after the run). The log is
    # flushed as it goes, so an interrupted transfer keeps its rows.
    if hasattr(signal, "SIGINT"):
        try:
            signal.signal(signal.SIGINT, signal.SIG_DFL)
        except ValueError:  # not the main thread
            pass
    # cli_main takes the arguments without the program name (it names the
    # program "melarm", as the binary, whether started as a console script
    # or as `python -m melarm`).
    # The process is the command line: it owns Ctrl-C, as the binary does.
    code = _melarm.cli_main(args, own_signals=True)
    sys.stdout.flush()
    sys.exit(code)


if __name__ == "__main__":
    main()
