"""Execute notebooks headless (no outputs are written back): python run.py NB.ipynb ...

The notebooks read the run folder named by the LANDMARK_RUNS environment variable.
Exit status 1 if any notebook fails, with the failing cell's error on stderr.
"""
import os
import sys

import nbformat
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError


def main(paths):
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
            print(f"run.py: {path}: ok")
        except CellExecutionError as e:
            failed += 1
            print(f"run.py: {path}: failed\n{e}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    if len(sys.argv) < 2:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1:]))
