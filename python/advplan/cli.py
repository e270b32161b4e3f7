"""The ``advplan`` command line."""

from __future__ import annotations

import argparse
import sys


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="advplan", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    commands.add_parser("demo", help="load the human arm, show forward kinematics and collision checks")
    args = parser.parse_args(argv)
    if args.command == "demo":
        from advplan.demo import run

        run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
