import sys

from mimic.cli import main

if __name__ == "__main__":  # not again in a worker process (multiprocessing imports the main module)
    sys.exit(main())
