"""The FMU host of the Python package: ``python -m capsimo._fmu_host`` serves
one isolated FMU instance on stdin/stdout (binary frames) until its parent
shuts it down. capsimo starts it for FMU plants with ``isolation = "process"``;
it is not meant to be run by hand."""

import sys

from capsimo._capsimo import _fmu_host_serve

if __name__ == "__main__":
    sys.exit(_fmu_host_serve())
