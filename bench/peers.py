"""The peers' sources for the benches, provided at bench time and never committed.

    python bench/peers.py fusion|vqf      prints the folder (exit 1, with a note on stderr, if unavailable)

- x-io Fusion's C core: the Fusion/ folder of the imufusion 1.3.3 sdist, downloaded from PyPI once, checked
  against its sha256 and unpacked into $XDG_CACHE_HOME/sepahrs/peers/imufusion-1.3.3 (~/.cache without it).
- VQF's C++: the cpp/ folder of the installed `vqf` package.
fusion_sources() and vqf_sources() return the folder, or None with a note on stderr when the sources cannot be
had (offline, not installed).
"""
import hashlib
import http.client
import io
import os
import shutil
import sys
import tarfile
import tempfile
import urllib.request
from pathlib import Path

FUSION_VERSION = "1.3.3"
FUSION_SDIST = f"imufusion-{FUSION_VERSION}"
FUSION_URL = ("https://files.pythonhosted.org/packages/aa/5e/"
              f"c2bd75da78da778816dc576dcfac5a6dff2aeca3d7658cb19082d1e65465/{FUSION_SDIST}.tar.gz")  # PyPI's
FUSION_SHA256 = "b2175e5ed1e1cca95ef8673432d1f089037f957cde4325a510738c9e7ad3b87d"
FUSION_FOLDER = "Fusion"  # in the sdist: the C library (FusionAhrs.c, FusionMath.h, ...)
DOWNLOAD_TIMEOUT = 60  # s


def note(message):
    print(f"peers: {message}", file=sys.stderr)


def cache_folder():
    """The folder the peers' downloaded sources are kept in."""
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "sepahrs" / "peers"


def verified_sdist():
    """The imufusion sdist's bytes, or None (with a note) if the download fails or its sha256 differs."""
    try:
        with urllib.request.urlopen(FUSION_URL, timeout=DOWNLOAD_TIMEOUT) as response:
            data = response.read()
    except (OSError, http.client.HTTPException) as error:
        note(f"downloading {FUSION_URL} failed ({error}): no x-io Fusion figures")
        return None
    digest = hashlib.sha256(data).hexdigest()
    if digest != FUSION_SHA256:
        note(f"{FUSION_URL} has sha256 {digest}, not {FUSION_SHA256}: no x-io Fusion figures")
        return None
    return data


def unpacked_fusion(data, target):
    """Writes the sdist's Fusion/ files (regular files, no other path) into target/Fusion; returns that folder."""
    prefix = f"{FUSION_SDIST}/{FUSION_FOLDER}/"
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(dir=target.parent))
    (staging / FUSION_FOLDER).mkdir()
    with tarfile.open(fileobj=io.BytesIO(data)) as sdist:
        for member in sdist.getmembers():
            name = member.name[len(prefix):]
            if member.isfile() and member.name.startswith(prefix) and name and "/" not in name:
                (staging / FUSION_FOLDER / name).write_bytes(sdist.extractfile(member).read())
    shutil.rmtree(target, ignore_errors=True)  # an incomplete copy
    os.replace(staging, target)
    return target / FUSION_FOLDER


def fusion_sources():
    """The folder of x-io Fusion's C sources (FusionAhrs.c, ...), downloaded on first use; None if unavailable."""
    target = cache_folder() / FUSION_SDIST
    if (target / FUSION_FOLDER / "FusionAhrs.c").is_file():
        return target / FUSION_FOLDER
    data = verified_sdist()
    if data is None:
        return None
    try:
        return unpacked_fusion(data, target)
    except OSError as error:
        note(f"unpacking {FUSION_SDIST} into {target} failed ({error}): no x-io Fusion figures")
        return None


def vqf_sources():
    """The folder of VQF's C++ sources (vqf.cpp, vqf.hpp) in the installed vqf package; None if unavailable."""
    try:
        import vqf
    except ImportError:
        note("the vqf package is not installed: no VQF figures")
        return None
    folder = Path(vqf.__file__).parent / "cpp"
    if not (folder / "vqf.cpp").is_file():
        note(f"no vqf.cpp in {folder}: no VQF figures")
        return None
    return folder


SOURCES = {"fusion": fusion_sources, "vqf": vqf_sources}


def main(argv=None):
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1 or args[0] not in SOURCES:
        print(f"usage: peers.py {'|'.join(SOURCES)}", file=sys.stderr)
        return 2
    folder = SOURCES[args[0]]()
    if folder is None:
        return 1
    print(folder)
    return 0


if __name__ == "__main__":
    sys.exit(main())
