"""The usage check every Python script here shares: its docstring is its usage."""
import sys


def check_args(doc, least, most=None):
    """Prints `doc` and exits: 0 on -h/--help, 2 on a wrong number of arguments."""
    args = sys.argv[1:]
    if args[:1] in (["-h"], ["--help"]):
        print(doc.strip())
        sys.exit(0)
    if len(args) < least or (most is not None and len(args) > most):
        print(doc.strip(), file=sys.stderr)
        sys.exit(2)
