"""Build, cache and verify hmadem's LAMMPS plugin (the ``.so`` of pfc_bond.cpp,
fix_pfc_state.cpp, pfc_breaks.cpp and low_mode.cpp).

- **Key**: the SHA-256 of every input of the build (:func:`key_inputs`): the compiler
  (resolved path, ``--version``, the wrapper's ``-show`` line), every flag, the CPU
  features the flags need, the LAMMPS version (wheel, ``lammps.__version__`` and its
  header date, passed as ``-DHMADEM_LAMMPS_VERSION`` so LAMMPS's plugin version check
  compares the right thing), the LAMMPS and mpich folders (rpaths) and the sources.
- **Build**: under a lock file in the cache folder, into a private temporary file; the
  output is checked (ELF, ``lammpsplugin_init`` exported, loaded by a child ``lmp`` that
  lists the four styles and no version mismatch) before it and its sidecar
  ``<name>.so.json`` (sha256, size, key, inputs) are renamed into place.
- **Load**: :func:`verify` before every use: the cache folder is yours and not
  world-writable (else a one-line refusal), the file and its sidecar are regular files
  (no symlinks) of yours, not group/world-writable, and the file's size and sha256 are
  the sidecar's and its CPU features this CPU's. A file that fails is rebuilt into
  place, never loaded.
"""

from __future__ import annotations

import contextlib
import datetime
import fcntl
import functools
import hashlib
import json
import os
import platform
import re
import shutil
import stat
import subprocess
import sys
import tempfile
from importlib import resources
from pathlib import Path

from ...errors import EngineError

SOURCES = ("pfc_bond.cpp", "fix_pfc_state.cpp", "pfc_breaks.cpp", "low_mode.cpp")
#: headers the sources include (part of the cache key, not compiled alone)
HEADERS = ("pfc_bond.h",)
#: compiler flags (part of the cache key). Hidden visibility lets the compiler inline the
#: style's own methods; only lammpsplugin_init is exported.
CXXFLAGS = ("-O3", "-std=c++17", "-fPIC", "-shared", "-fvisibility=hidden",
            "-fno-semantic-interposition", "-DLAMMPS_SMALLBIG")
#: added when the CPU has AVX2 and FMA (x86-64 Linux) and HMADEM_PLUGIN_PORTABLE is not
#: set: fused multiply-adds cut the bond loop's instructions by about 15 %. The features
#: they need are in the key and the sidecar, and checked at load: such a build is never
#: loaded on a CPU without them.
CPU_CXXFLAGS = ("-mavx2", "-mfma", "-ffp-contract=fast")
#: the CPU feature (/proc/cpuinfo flag) each CPU-specific flag needs
FLAG_FEATURES = {"-mavx2": "avx2", "-mfma": "fma"}
#: the styles the plugin registers (checked in a child lmp before a build is cached)
STYLES = ("bond style plugin hmadem/pfc", "compute style plugin hmadem/pfc/breaks",
          "fix style plugin hmadem/pfc/state", "fix style plugin hmadem/low_mode")
SIDECAR_FORMAT = 1
_MONTHS = ("Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec")


class PluginCacheError(EngineError):
    """A cached plugin failed verification (the reason is the message); it is rebuilt."""


# --------------------------------------------------------------------------- inputs

@functools.cache
def cpu_features() -> frozenset[str]:
    """This CPU's feature flags (/proc/cpuinfo), empty off x86-64 Linux."""
    if platform.machine() not in ("x86_64", "AMD64"):
        return frozenset()
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return frozenset()
    flags = next((ln.split(":", 1)[1].split() for ln in text.splitlines() if ln.startswith("flags")), [])
    return frozenset(flags)


def cpu_flags() -> tuple[str, ...]:
    if os.environ.get("HMADEM_PLUGIN_PORTABLE") or not {"avx2", "fma"} <= cpu_features():
        return ()
    return CPU_CXXFLAGS


def required_features(flags) -> list[str]:
    return sorted({FLAG_FEATURES[f] for f in flags if f in FLAG_FEATURES})


def compile_flags() -> tuple[str, ...]:
    """The optimisation flags of this machine's build (part of the cache key)."""
    return CXXFLAGS + cpu_flags()


def source_dir() -> Path:
    return Path(str(resources.files(__package__)))


def source_hash() -> str:
    h = hashlib.sha256()
    for name in SOURCES + HEADERS:
        p = source_dir() / name
        if not p.is_file():
            raise EngineError(f"hmadem plugin source missing: {p} (reinstall hmadem)")
        h.update(name.encode() + b"\0" + p.read_bytes())
    return h.hexdigest()


def lammps_dir() -> Path:
    """Folder of the installed LAMMPS wheel (holds include/lammps and liblammps.so.0)."""
    from importlib import util

    spec = util.find_spec("lammps")
    if spec is None or not spec.origin:
        raise EngineError("cannot build the hmadem plugin: the LAMMPS Python module is not "
                          "installed (pip install 'lammps[mpi]')")
    return Path(spec.origin).resolve().parent


def lammps_version() -> str:
    """The installed LAMMPS wheel's version (from its package metadata)."""
    from importlib import metadata

    try:
        return metadata.version("lammps")
    except metadata.PackageNotFoundError as exc:
        raise EngineError("cannot build the hmadem plugin: the lammps wheel is not "
                          "installed (pip install 'lammps[mpi]')") from exc


def lammps_version_string() -> str:
    """The version string of the installed LAMMPS (``LAMMPS_VERSION``, e.g. "22 Jul 2025",
    what ``lmp->version`` holds and LAMMPS compares a plugin's record with), from the
    module's ``__version__`` (which the module checks against liblammps at start-up;
    :func:`_check_header_version` checks it against ``lmp -h`` at build time)."""
    text = (lammps_dir() / "__init__.py").read_text(errors="replace")
    m = re.search(r"^__version__\s*=\s*(\d{8})\s*$", text, re.M)
    if not m:
        raise EngineError(f"cannot build the hmadem plugin: no __version__ in {lammps_dir()}/__init__.py "
                          "(reinstall lammps)")
    d = datetime.datetime.strptime(m.group(1), "%Y%m%d")
    return f"{d.day} {_MONTHS[d.month - 1]} {d.year}"


def find_compiler() -> Path:
    """The MPI C++ compiler wrapper: ``$HMADEM_MPICXX``, else the venv's ``mpicxx``
    (mpich wheel), else one on PATH."""
    env = os.environ.get("HMADEM_MPICXX")
    cands = [Path(env)] if env else []
    cands.append(Path(sys.executable).parent / "mpicxx")
    which = shutil.which("mpicxx")
    if which:
        cands.append(Path(which))
    for c in cands:
        if c.is_file() and os.access(c, os.X_OK):
            return c
    raise EngineError("cannot build the hmadem plugin: no MPI C++ compiler (mpicxx) found "
                      f"beside {sys.executable} or on PATH (pip install mpich; set HMADEM_MPICXX)")


def _output(cmd: list[str]) -> str:
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        return ""
    return (res.stdout + res.stderr).strip() if res.returncode == 0 else ""


@functools.cache
def _compiler_identity(path: str, mtime_ns: int, size: int) -> dict:
    show = _output([path, "-show"])
    backend = shutil.which(show.split()[0]) if show else None
    return {"path": path, "version": _output([path, "--version"]), "show": show,
            "backend": str(Path(backend).resolve()) if backend else ""}


def compiler_identity(cxx: Path) -> dict:
    """The compiler as the key sees it: resolved path, ``--version`` output, the wrapper's
    ``-show`` line and the resolved compiler that line names."""
    p = cxx.resolve()
    st = p.stat()
    return _compiler_identity(str(p), st.st_mtime_ns, st.st_size)


def mpich_lib_dir() -> Path | None:
    """mpich's lib folder (holds libmpi.so.12), None without the mpich wheel."""
    from importlib import metadata

    try:
        files = metadata.files("mpich") or []
    except metadata.PackageNotFoundError:
        return None
    lib = next((f for f in files if str(f).endswith("libmpi.so.12")), None)
    return Path(lib.locate()).resolve().parent if lib else None


def link_flags() -> tuple[str, ...]:
    """rpaths to the LAMMPS wheel's and mpich's folders: the plugin finds liblammps.so.0
    and libmpi.so.12 without LD_LIBRARY_PATH."""
    dirs = [lammps_dir()] + [d for d in [mpich_lib_dir()] if d]
    return tuple(f"-Wl,-rpath,{d}" for d in dirs)


def all_flags() -> tuple[str, ...]:
    inc = lammps_dir() / "include" / "lammps"
    return (*compile_flags(), f'-DHMADEM_LAMMPS_VERSION="{lammps_version_string()}"', f"-I{inc}",
            *link_flags())


def key_inputs() -> dict:
    """Everything the build depends on (hashed into the cache key)."""
    flags = all_flags()
    return {"compiler": compiler_identity(find_compiler()), "flags": list(flags),
            "cpu_features": required_features(flags), "lammps_wheel": lammps_version(),
            "lammps_version": lammps_version_string(), "liblammps": str(lammps_dir() / "liblammps.so.0"),
            "sources": source_hash(), "platform": f"{platform.system()}-{platform.machine()}"}


def key_of(inputs: dict) -> str:
    return hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()[:16]


def cache_dir() -> Path:
    env = os.environ.get("HMADEM_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "hmadem"


def file_name(inputs: dict) -> str:
    ver = inputs["lammps_wheel"].replace("/", "_").replace(" ", "_")
    return f"hmadem_pfc-lammps{ver}-{key_of(inputs)}.so"


def sidecar_of(so: Path) -> Path:
    return so.with_name(so.name + ".json")


# --------------------------------------------------------------------------- checks

def check_folder(d: Path) -> None:
    """Refuse (one line, EngineError) a cache folder that is not yours or is
    world-writable: another user could plant a library in it."""
    try:
        st = d.stat()
    except OSError as exc:
        raise EngineError(f"hmadem plugin cache folder {d} cannot be read: {exc.strerror} "
                          "(set HMADEM_CACHE to a private folder)") from exc
    if not stat.S_ISDIR(st.st_mode):
        raise EngineError(f"hmadem plugin cache folder {d} is not a folder (set HMADEM_CACHE "
                          "to a private folder)")
    if st.st_uid != os.geteuid():
        raise EngineError(f"hmadem plugin cache folder {d} is owned by uid {st.st_uid}, not you: "
                          "set HMADEM_CACHE to a folder of your own")
    if st.st_mode & stat.S_IWOTH:
        raise EngineError(f"hmadem plugin cache folder {d} is world-writable: chmod o-w it, or "
                          "set HMADEM_CACHE to a private folder")


def _check_own_file(fd: int, path: Path) -> os.stat_result:
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        raise PluginCacheError(f"{path} is not a regular file")
    if st.st_uid != os.geteuid():
        raise PluginCacheError(f"{path} is owned by uid {st.st_uid}, not you")
    if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        raise PluginCacheError(f"{path} is group- or world-writable")
    return st


def _open_own(path: Path) -> int:
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise PluginCacheError(f"{path} does not exist") from None
    except OSError as exc:  # ELOOP: a symlink
        what = "is a symlink" if path.is_symlink() else f"cannot be opened ({exc.strerror})"
        raise PluginCacheError(f"{path} {what}") from None
    try:
        _check_own_file(fd, path)
    except BaseException:
        os.close(fd)
        raise
    return fd


def _read_sidecar(so: Path) -> dict:
    side = sidecar_of(so)
    fd = _open_own(side)
    with os.fdopen(fd, "rb") as fh:
        raw = fh.read(1 << 20)
    try:
        rec = json.loads(raw)
    except ValueError:
        raise PluginCacheError(f"{side} is not valid JSON") from None
    if not isinstance(rec, dict) or rec.get("format") != SIDECAR_FORMAT:
        raise PluginCacheError(f"{side} is not a hmadem plugin record")
    return rec


def sha256_fd(fd: int) -> str:
    h = hashlib.sha256()
    with os.fdopen(os.dup(fd), "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def verify(so: Path, key: str | None = None) -> dict:
    """The sidecar record of ``so`` if the file may be loaded, else PluginCacheError
    (the reason). The folder is checked first (EngineError: refused, not rebuilt)."""
    check_folder(so.parent)
    rec = _read_sidecar(so)
    if key is not None and rec.get("key") != key:
        raise PluginCacheError(f"{sidecar_of(so)} records key {rec.get('key')!r}, not {key}")
    fd = _open_own(so)
    try:
        size = os.fstat(fd).st_size
        if size != rec.get("size"):
            raise PluginCacheError(f"{so} is {size} bytes, its record says {rec.get('size')}")
        digest = sha256_fd(fd)
    finally:
        os.close(fd)
    if digest != rec.get("sha256"):
        raise PluginCacheError(f"{so} sha256 {digest[:12]}... is not its record's")
    lacking = set(rec.get("cpu_features", [])) - cpu_features()
    if lacking:
        raise PluginCacheError(f"{so} was built for CPU features {', '.join(sorted(lacking))} "
                               "this CPU lacks")
    return {**rec, "path": str(so), "verified": True}


# --------------------------------------------------------------------------- build

@contextlib.contextmanager
def build_lock(d: Path, name: str):
    """An exclusive flock on ``<name>.lock`` in ``d``: one build at a time per key."""
    fd = os.open(d / f"{name}.lock", os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o600)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def child_env() -> dict:
    """This environment without an MPI launcher's variables (a child lmp must not join
    the parent's MPI job)."""
    return {k: v for k, v in os.environ.items()
            if not k.startswith(("PMI_", "PMIX_", "HYDRA_", "MPIR_", "OMPI_", "MPI_LOCAL"))}


def _check_header_version(expected: str) -> None:
    """``lmp -h`` names the version the module's __version__ gave (the -D string)."""
    from ..engine import lmp_executable

    try:
        out = subprocess.run([lmp_executable(), "-h"], capture_output=True, text=True,
                             env=child_env(), timeout=120).stdout
    except (OSError, subprocess.SubprocessError):
        return
    m = re.search(r"Simulator - (\d{1,2} [A-Z][a-z]{2} \d{4})", out)
    if m and m.group(1) != expected:
        raise EngineError(f"cannot build the hmadem plugin: lmp says LAMMPS {m.group(1)}, the lammps "
                          f"module {expected} (reinstall lammps)")


def check_output(path: Path, cxx: Path, expected_version: str) -> list[str]:
    """Refuse (EngineError) a compiler output that is not a loadable plugin: ELF,
    ``lammpsplugin_init`` exported, loaded by a child ``lmp`` with the four styles and
    no version mismatch. Returns the styles LAMMPS listed."""
    from ...safety import check_path
    from ..engine import lmp_executable

    bad = f"cannot build the hmadem plugin: {cxx} exited 0 but wrote"
    with open(path, "rb") as fh:
        if fh.read(4) != b"\x7fELF":
            raise EngineError(f"{bad} a file that is not a shared library (not ELF); fix the compiler "
                              "or set HMADEM_MPICXX")
    nm = shutil.which("nm")
    if nm:
        syms = _output([nm, "-D", "--defined-only", str(path)])
        if not re.search(r"\blammpsplugin_init\b", syms):
            raise EngineError(f"{bad} a library that does not export lammpsplugin_init; fix the "
                              "compiler or set HMADEM_MPICXX")
    cmd = f"plugin load {check_path(str(path), 'hmadem plugin path')}\nplugin list\n"
    try:
        res = subprocess.run([lmp_executable(), "-nocite", "-log", "none", "-echo", "none"], input=cmd,
                             capture_output=True, text=True, env=child_env(), timeout=300)
        out = res.stdout + res.stderr
    except (OSError, subprocess.SubprocessError) as exc:
        raise EngineError(f"cannot check the hmadem plugin build: lmp did not run ({exc})") from exc
    missing = [s for s in STYLES if s not in out]
    if res.returncode != 0 or missing:
        err = next((ln.strip() for ln in out.splitlines() if "ERROR" in ln), f"lmp exit {res.returncode}")
        raise EngineError(f"{bad} a library LAMMPS does not load as the plugin ({err}; missing "
                          f"{', '.join(missing) or 'none'}); fix the compiler or set HMADEM_MPICXX")
    m = re.search(r"compiled for LAMMPS version (.+?), loaded into LAMMPS version (.+)", out)
    if m:
        raise EngineError(f"cannot build the hmadem plugin: it records LAMMPS {m.group(1).strip()}, "
                          f"loaded into {m.group(2).strip()} (expected {expected_version}; reinstall lammps)")
    return [s for s in STYLES if s in out]


def run_compiler(cmd: list[str], cxx: Path) -> None:
    """Run the compile line; EngineError (first error line) if it fails."""
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise EngineError(f"cannot build the hmadem plugin: {cxx} failed to run: {exc}") from exc
    if res.returncode != 0:
        err = (res.stderr or res.stdout).strip().splitlines()
        first = next((ln for ln in err if "error" in ln), err[0] if err else "no output")
        if "No such file" in first or "not found" in first:
            raise EngineError(f"cannot build the hmadem plugin: {first.strip()}")
        raise EngineError(f"cannot build the hmadem plugin ({cxx}): {first.strip()}",
                          log_tail="\n".join(err[-30:]), deck=" ".join(cmd))


def _write_private(d: Path, prefix: str, data: bytes | None = None) -> str:
    fd, tmp = tempfile.mkstemp(prefix=prefix + ".", suffix=".tmp", dir=d)
    with os.fdopen(fd, "wb") as fh:
        if data is not None:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    return tmp


def compile_into(dest: Path, inputs: dict) -> dict:
    """Compile the plugin to a private temporary file, check it, and rename it and its
    sidecar into ``dest`` (the caller holds the build lock). Returns the record."""
    ldir = lammps_dir()
    inc, lib = ldir / "include" / "lammps", ldir / "liblammps.so.0"
    for what, p in (("LAMMPS header bond.h", inc / "bond.h"), ("LAMMPS header atom.h", inc / "atom.h")):
        if not p.is_file():
            raise EngineError(f"cannot build the hmadem plugin: {what} missing (looked in {inc})")
    if not lib.is_file():
        raise EngineError(f"cannot build the hmadem plugin: LAMMPS library missing ({lib})")
    cxx = find_compiler()
    _check_header_version(inputs["lammps_version"])
    tmp = _write_private(dest.parent, dest.name)
    side_tmp = None
    try:
        run_compiler([str(cxx), *inputs["flags"], *[str(source_dir() / s) for s in SOURCES],
                      "-o", tmp, str(lib)], cxx)
        os.chmod(tmp, 0o755)
        styles = check_output(Path(tmp), cxx, inputs["lammps_version"])
        fd = _open_own(Path(tmp))
        try:
            size, digest = os.fstat(fd).st_size, sha256_fd(fd)
        finally:
            os.close(fd)
        rec = {"format": SIDECAR_FORMAT, "file": dest.name, "key": key_of(inputs), "sha256": digest,
               "size": size, "lammps_version": inputs["lammps_version"],
               "cpu_features": inputs["cpu_features"], "styles": styles, "key_inputs": inputs}
        side_tmp = _write_private(dest.parent, sidecar_of(dest).name,
                                  json.dumps(rec, indent=1, sort_keys=True).encode())
        os.chmod(side_tmp, 0o644)
        os.replace(tmp, dest)          # atomic; readers between the two renames see a
        os.replace(side_tmp, sidecar_of(dest))  # mismatch, wait for the lock, re-verify
    finally:
        for t in (tmp, side_tmp):
            if t and os.path.lexists(t):
                os.unlink(t)
    return rec
