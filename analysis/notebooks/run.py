"""Execute notebooks headless: python run.py [--out DIR] NB.ipynb ...

The notebooks read the run folder named by the LANDMARK_RUNS environment variable. Nothing is
written back to them; with --out DIR each executed notebook, outputs included, is saved as
DIR/<name>.ipynb (the test reads what the notebooks printed and drew there).
Exit status 1 if any notebook fails, with the failing cell's error on stderr.
"""
import os
import sys

import nbformat
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError


def main(paths, out=None):
    failed = 0
    for path in paths:
        nb = nbformat.read(path, as_version=4)
        client = NotebookClient(
            nb,
            timeout=600,
            kernel_name="python3",
            resources={"metadata": {"path": os.path.dirname(os.path.abspath(path))}},
        )
        try:
            client.execute()
            if out:
                os.makedirs(out, exist_ok=True)
                nbformat.write(nb, os.path.join(out, os.path.basename(path)))
            print(f"run.py: {path}: ok")
        except CellExecutionError as e:
            failed += 1
            print(f"run.py: {path}: failed\n{e}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    args = sys.argv[1:]
    out = None
    if args[:1] == ["--out"]:
        if len(args) < 2:
            print(__doc__, file=sys.stderr)
            sys.exit(2)
        out, args = args[1], args[2:]
    if not args:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(args, out))
