"""Run a command-line ``main`` in-process for the tests: ``(exit status, stdout, stderr)``."""


def run_cli(main, capsys, *argv):
    """``main([str(a) for a in argv])`` with argparse's ``SystemExit`` turned into its code."""
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse errors
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err
