"""Where the BROAD data is: the folder of its trials' .mat files (and trials.json).

BROAD (D. Laidig, M. Caruso, A. Cereatti, T. Seel, Data 6(7):72, 2021, CC BY 4.0) is published at
https://github.com/dlaidig/broad; its folder data_mat/ holds what is needed.
"""
import os
from pathlib import Path

ENVIRONMENT_VARIABLE = "SEPAHRS_BROAD"
BESIDE_REPOSITORY = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "broad"
WHERE = (f"set {ENVIRONMENT_VARIABLE} to a folder of BROAD's trial .mat files (data_mat/ of "
         f"https://github.com/dlaidig/broad)")


def broad_folder():
    """The BROAD folder: $SEPAHRS_BROAD if set, else ../shared/data/broad beside the repository where it
    exists, else None."""
    if os.environ.get(ENVIRONMENT_VARIABLE):
        return Path(os.environ[ENVIRONMENT_VARIABLE]).expanduser()
    return BESIDE_REPOSITORY if BESIDE_REPOSITORY.is_dir() else None
