"""Issue 25, the plugin cache as an attacker and a faulty disk see it: a library planted
under the plugin's name (directly, through a symlink, by another user, in a
world-writable folder), a truncated cached .so, a compiler that exits 0 and writes
garbage, and a library whose plugin record names another LAMMPS version. Each is rebuilt
into place or refused with one line; none is ever loaded (the planted libraries write a
marker file from their constructor, which must never appear).

The real plugin is compiled once per module (about 10 s); a rebuild in these tests runs
the real build path (lock, output checks in a child lmp, sidecar, renames) with the
compile step itself replaced by a copy of that build."""

import hashlib
import json
import multiprocessing
import os
import shutil
import subprocess
import textwrap
import time
from pathlib import Path

import pytest

from hmadem.errors import EngineError
from hmadem.lmp import plugin as pfc
from hmadem.lmp.plugin import cache

pytestmark = [pytest.mark.robustness, pytest.mark.lammps]

TINY = r"""
#include <stdio.h>
#include <stdlib.h>
typedef struct { const char *version, *style, *name, *info, *author;
                 union { void *v1; void *v2; } creator; void *handle; } rec_t;
typedef void (*regfunc_t)(rec_t *, void *);
#ifdef MARKER
__attribute__((constructor)) static void planted(void) {
  FILE *f = fopen(MARKER, "w"); if (f) { fputs("loaded\n", f); fclose(f); } }
#endif
static void *never(void *a) { (void) a; abort(); return 0; }
void lammpsplugin_init(void *lmp, void *handle, void *regfunc) {
#ifdef VERSION
  static const char *names[4][2] = {{"bond", "hmadem/pfc"}, {"compute", "hmadem/pfc/breaks"},
                                    {"fix", "hmadem/pfc/state"}, {"fix", "hmadem/low_mode"}};
  for (int i = 0; i < 4; ++i) {
    rec_t r = {VERSION, names[i][0], names[i][1], "tiny", "test", {never}, handle};
    ((regfunc_t) regfunc)(&r, lmp);
  }
#else
  (void) lmp; (void) handle; (void) regfunc;
#endif
}
"""


def tiny_lib(d: Path, name: str, *defines: str) -> Path:
    src = d / "tiny.c"
    src.write_text(TINY)
    out = d / name
    subprocess.run(["cc", "-shared", "-fPIC", *[f"-D{x}" for x in defines], str(src), "-o", str(out)],
                   check=True)
    return out


def sha(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    """The real plugin, compiled once into a private cache: (path of the .so, its sidecar)."""
    d = tmp_path_factory.mktemp("good-cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("HMADEM_CACHE", str(d))
        so = pfc.ensure_plugin()
    return so, cache.sidecar_of(so)


@pytest.fixture(scope="module")
def marker_lib(tmp_path_factory):
    """A planted library: its constructor writes the marker file."""
    d = tmp_path_factory.mktemp("planted")
    marker = d / "MARKER-written"
    return tiny_lib(d, "evil.so", f'MARKER="{marker}"'), marker


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    d = tmp_path / "cache"
    d.mkdir(mode=0o700)
    monkeypatch.setenv("HMADEM_CACHE", str(d))
    return d


@pytest.fixture
def copy_compiler(good, monkeypatch):
    """The compile step replaced by a copy of the module's real build (the rest of the
    build path runs for real); the list counts the compiles."""
    calls = []

    def run(cmd, cxx):
        calls.append(cmd)
        shutil.copyfile(good[0], cmd[cmd.index("-o") + 1])

    monkeypatch.setattr(cache, "run_compiler", run)
    return calls


def assert_rebuilt(dest: Path, good, marker: Path, calls) -> None:
    assert len(calls) == 1
    assert dest.is_file() and not dest.is_symlink()
    assert sha(dest) == sha(good[0]) == json.loads(cache.sidecar_of(dest).read_text())["sha256"]
    assert not marker.exists(), "the planted library was loaded"
    assert not [p for p in dest.parent.iterdir() if p.suffix == ".tmp"]


def one_line(exc) -> str:
    msg = str(exc.value)
    assert "\n" not in msg, msg
    return msg


def test_planted_library_is_rebuilt_never_loaded(cache_dir, good, marker_lib, copy_compiler):
    lib, marker = marker_lib
    dest = pfc.plugin_path()
    shutil.copyfile(lib, dest)
    assert pfc.ensure_plugin() == dest
    assert_rebuilt(dest, good, marker, copy_compiler)
    with pytest.raises(EngineError) as exc:       # loaded by path, without a record: refused
        pfc.plugin_load_command(lib)
    assert "refusing to load the hmadem plugin" in one_line(exc)
    from hmadem.lmp.engine import Engine

    with Engine() as e:                            # what the runs load: the rebuilt plugin
        e.commands([pfc.plugin_load_command(), "plugin list"])
    assert not marker.exists()


def test_planted_library_with_the_genuine_record_is_rebuilt(cache_dir, good, marker_lib, copy_compiler):
    """The attacker also copies the real build's sidecar: the sha256 differs."""
    lib, marker = marker_lib
    dest = pfc.plugin_path()
    shutil.copyfile(lib, dest)
    shutil.copyfile(good[1], cache.sidecar_of(dest))
    with pytest.raises(cache.PluginCacheError, match="is .* bytes, its record says"):
        cache.verify(dest)
    pfc.ensure_plugin()
    assert_rebuilt(dest, good, marker, copy_compiler)


@pytest.mark.skipif(os.geteuid() != 0, reason="needs root to chown to another user")
def test_library_of_another_user_with_a_matching_record_is_rebuilt(cache_dir, good, marker_lib,
                                                                   copy_compiler):
    """Another user's library with a sidecar that matches it (size, sha256, key): refused
    by owner, rebuilt."""
    lib, marker = marker_lib
    dest = pfc.plugin_path()
    shutil.copyfile(lib, dest)
    rec = {**json.loads(good[1].read_text()), "sha256": sha(lib), "size": lib.stat().st_size}
    cache.sidecar_of(dest).write_text(json.dumps(rec))
    for p in (dest, cache.sidecar_of(dest)):
        os.chown(p, 12345, 12345)
    with pytest.raises(cache.PluginCacheError, match="owned by uid 12345"):
        cache.verify(dest)
    pfc.ensure_plugin()
    assert_rebuilt(dest, good, marker, copy_compiler)


def test_group_writable_cached_file_is_rebuilt(cache_dir, good, copy_compiler, marker_lib):
    dest = pfc.plugin_path()
    shutil.copyfile(good[0], dest)
    shutil.copyfile(good[1], cache.sidecar_of(dest))
    os.chmod(dest, 0o775)
    with pytest.raises(cache.PluginCacheError, match="group- or world-writable"):
        cache.verify(dest)
    pfc.ensure_plugin()
    assert_rebuilt(dest, good, marker_lib[1], copy_compiler)


@pytest.mark.parametrize("target", ["planted", "genuine"])
def test_symlink_under_the_plugins_name_is_replaced_not_followed(cache_dir, tmp_path, good, marker_lib,
                                                                copy_compiler, target):
    """A link to a planted library, or even to a genuine build with its record beside
    the link: never loaded through the link; replaced by a regular file, its target untouched."""
    lib, marker = marker_lib
    dest = pfc.plugin_path()
    link_to = lib if target == "planted" else good[0]
    before = sha(link_to)
    dest.symlink_to(link_to)
    shutil.copyfile(good[1], cache.sidecar_of(dest))
    with pytest.raises(cache.PluginCacheError, match="is a symlink"):
        cache.verify(dest)
    with pytest.raises(EngineError) as exc:
        pfc.plugin_load_command(dest)
    assert "is a symlink" in one_line(exc)
    pfc.ensure_plugin()
    assert_rebuilt(dest, good, marker, copy_compiler)
    assert sha(link_to) == before


def test_symlinked_sidecar_is_rebuilt(cache_dir, tmp_path, good, copy_compiler, marker_lib):
    dest = pfc.plugin_path()
    shutil.copyfile(good[0], dest)
    (cache.sidecar_of(dest)).symlink_to(good[1])
    with pytest.raises(cache.PluginCacheError, match="is a symlink"):
        cache.verify(dest)
    pfc.ensure_plugin()
    assert_rebuilt(dest, good, marker_lib[1], copy_compiler)


def test_world_writable_cache_folder_is_refused_in_one_line(cache_dir, marker_lib, copy_compiler):
    lib, marker = marker_lib
    os.chmod(cache_dir, 0o777)
    shutil.copyfile(lib, cache_dir / pfc.file_name(pfc.key_inputs()))
    for call in (pfc.ensure_plugin, pfc.plugin_path, lambda: pfc.plugin_load_command()):
        with pytest.raises(EngineError) as exc:
            call()
        msg = one_line(exc)
        assert str(cache_dir) in msg and "world-writable: chmod o-w" in msg
    assert not copy_compiler and not marker.exists()


@pytest.mark.skipif(os.geteuid() != 0, reason="needs root to chown to another user")
def test_cache_folder_of_another_user_is_refused_in_one_line(cache_dir, copy_compiler):
    os.chown(cache_dir, 12345, 12345)
    with pytest.raises(EngineError) as exc:
        pfc.ensure_plugin()
    msg = one_line(exc)
    assert str(cache_dir) in msg and "owned by uid 12345" in msg and "HMADEM_CACHE" in msg
    assert not copy_compiler


def test_truncated_cached_library_is_rebuilt(cache_dir, tmp_path, good, copy_compiler, marker_lib):
    """A .so cut short (it would SIGBUS on load) is caught by its size and hash."""
    dest = pfc.plugin_path()
    shutil.copyfile(good[0], dest)
    shutil.copyfile(good[1], cache.sidecar_of(dest))
    assert cache.verify(dest)["verified"]
    with open(dest, "r+b") as fh:
        fh.truncate(dest.stat().st_size // 2)
    with pytest.raises(EngineError) as exc:
        pfc.plugin_load_command(dest)
    assert "bytes, its record says" in one_line(exc)
    pfc.ensure_plugin()
    assert_rebuilt(dest, good, marker_lib[1], copy_compiler)
    # same size, one byte flipped: the sha256 catches it
    data = bytearray(dest.read_bytes())
    data[len(data) // 2] ^= 0xFF
    dest.write_bytes(bytes(data))
    with pytest.raises(cache.PluginCacheError, match="sha256"):
        cache.verify(dest)


def fake_compiler(d: Path, body: str) -> Path:
    """An executable 'mpicxx' that ignores its input, runs ``body`` with $OUT the -o file
    and exits 0."""
    p = d / "mpicxx"
    p.write_text(textwrap.dedent(f"""\
        #!/bin/sh
        OUT=""
        while [ $# -gt 0 ]; do [ "$1" = "-o" ] && OUT="$2"; shift; done
        [ -n "$OUT" ] && {{ {body}; }}
        exit 0
        """))
    p.chmod(0o755)
    return p


@pytest.mark.parametrize("body, why", [
    ("echo garbage > $OUT", "not a shared library (not ELF)"),
    ("cp /bin/true $OUT", "does not export lammpsplugin_init"),
    ("cp {empty} $OUT", "LAMMPS does not load as the plugin"),
    ("cp {old} $OUT", "records LAMMPS 1 Jan 2000, loaded into 22 Jul 2025"),
])
def test_compiler_that_exits_0_with_garbage_caches_nothing(cache_dir, tmp_path, monkeypatch, body, why):
    """The output is checked before it is renamed into the cache: garbage, an ELF that
    is no plugin, a plugin registering no styles, and one whose record names another
    LAMMPS version (LAMMPS's own version check, read from its output) are refused."""
    libs = tmp_path / "libs"
    libs.mkdir()
    body = body.format(empty=tiny_lib(libs, "empty.so"), old=tiny_lib(libs, "old.so", 'VERSION="1 Jan 2000"'))
    monkeypatch.setenv("HMADEM_MPICXX", str(fake_compiler(tmp_path, body)))
    for _ in range(2):                         # and again: nothing was cached the first time
        with pytest.raises(EngineError) as exc:
            pfc.ensure_plugin()
        assert why in str(exc.value).splitlines()[0]
    assert sorted(p.suffix for p in cache_dir.iterdir()) == [".lock"]


def test_key_follows_the_lammps_version(cache_dir, monkeypatch):
    """A new LAMMPS (wheel or version string) gives a new key and file: a build for the
    old one is never picked up."""
    k0, p0 = pfc.plugin_key(), pfc.plugin_path()
    monkeypatch.setattr(cache, "lammps_version", lambda: "2025.7.22.5.0")
    k1, p1 = pfc.plugin_key(), pfc.plugin_path()
    monkeypatch.setattr(cache, "lammps_version_string", lambda: "10 Sep 2025")
    k2 = pfc.plugin_key()
    assert len({k0, k1, k2}) == 3 and p0 != p1
    assert '-DHMADEM_LAMMPS_VERSION="10 Sep 2025"' in pfc.key_inputs()["flags"]


def _race(args):
    d, log = args
    os.environ["HMADEM_CACHE"] = d

    def slow_copy(cmd, cxx):
        with open(log, "a") as fh:
            fh.write("compile\n")
        time.sleep(1.0)
        shutil.copyfile(os.environ["GOOD_SO"], cmd[cmd.index("-o") + 1])

    cache.run_compiler = slow_copy
    return str(pfc.ensure_plugin())


def test_concurrent_first_uses_build_once(cache_dir, tmp_path, good, monkeypatch):
    """Four processes asking at once: one build (under the lock), the same verified file."""
    monkeypatch.setenv("GOOD_SO", str(good[0]))
    log = tmp_path / "compiles.log"
    with multiprocessing.get_context("fork").Pool(4) as pool:
        paths = pool.map(_race, [(str(cache_dir), str(log))] * 4)
    assert len(set(paths)) == 1 and log.read_text().count("compile") == 1
    assert cache.verify(Path(paths[0]))["verified"]


def test_doctor_with_a_planted_library_in_a_world_writable_cache(cache_dir, marker_lib):
    """The issue's route: `hmadem doctor` on such a cache loads nothing, says why in one
    line and exits 1."""
    import sys

    lib, marker = marker_lib
    shutil.copyfile(lib, cache_dir / pfc.file_name(pfc.key_inputs()))
    os.chmod(cache_dir, 0o777)
    res = subprocess.run([str(Path(sys.executable).parent / "hmadem"), "doctor", "--json"],
                         capture_output=True, text=True, env=dict(os.environ), timeout=600)
    rep = json.loads(res.stdout)
    assert res.returncode == 1 and rep["plugin"]["loaded"] is False
    assert "world-writable: chmod o-w" in rep["plugin"]["error"] and str(cache_dir) in rep["plugin"]["error"]
    assert not marker.exists()
