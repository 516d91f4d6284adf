"""Issue 25 deliverable 3: the plugin build, on a real compile into a private cache.
The library finds liblammps and libmpi without LD_LIBRARY_PATH (rpaths), the cache key
covers every build input, the sidecar records what was built, the plugin record carries
the LAMMPS version it was compiled against, a build for CPU features this CPU lacks is
never loaded, and ``hmadem doctor --json`` shows the verified plugin."""

import hashlib
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from hmadem.errors import EngineError
from hmadem.lmp import plugin as pfc
from hmadem.lmp.plugin import cache

pytestmark = pytest.mark.lammps


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """The real plugin compiled once into a private cache: (.so path, cache folder)."""
    d = tmp_path_factory.mktemp("plugin-cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("HMADEM_CACHE", str(d))
        return pfc.ensure_plugin(), d


@pytest.fixture
def in_cache(built, monkeypatch):
    monkeypatch.setenv("HMADEM_CACHE", str(built[1]))
    return built[0]


def test_rpaths_find_liblammps_and_libmpi_in_a_clean_environment(built):
    so = built[0]
    dyn = subprocess.run(["readelf", "-d", str(so)], capture_output=True, text=True, check=True).stdout
    paths = re.search(r"\((?:RPATH|RUNPATH)\).*\[(.*)\]", dyn).group(1).split(":")
    assert str(pfc.lammps_dir()) in paths and str(cache.mpich_lib_dir()) in paths
    assert "liblammps.so.0" in dyn and "libmpi.so.12" in dyn
    # dlopen from a Python with an empty environment: no LD_LIBRARY_PATH, nothing preloaded
    res = subprocess.run([sys.executable, "-c", "import ctypes, sys; ctypes.CDLL(sys.argv[1]); "
                          "print('loaded')", str(so)], capture_output=True, text=True, env={})
    assert res.returncode == 0 and res.stdout.strip() == "loaded", res.stderr


def test_sidecar_records_the_build(in_cache):
    so = in_cache
    rec = json.loads(cache.sidecar_of(so).read_text())
    assert rec["sha256"] == hashlib.sha256(so.read_bytes()).hexdigest()
    assert rec["size"] == so.stat().st_size and rec["file"] == so.name
    assert rec["key"] == pfc.plugin_key() and rec["key"] in so.name
    assert rec["key_inputs"] == json.loads(json.dumps(pfc.key_inputs()))
    assert rec["styles"] == list(cache.STYLES)
    assert so.stat().st_mode & 0o022 == 0 and cache.sidecar_of(so).stat().st_mode & 0o022 == 0
    assert (so.parent.stat().st_mode & 0o777) == 0o700      # the folder ensure_plugin created
    assert pfc.ensure_plugin() == so                          # verified, not rebuilt
    assert so.stat().st_mtime_ns == pfc.ensure_plugin().stat().st_mtime_ns


def test_key_covers_compiler_flags_cpu_lammps_and_sources(in_cache, tmp_path, monkeypatch):
    inputs = pfc.key_inputs()
    cxx = inputs["compiler"]
    assert cxx["path"] == str(pfc.find_compiler().resolve()) and cxx["version"] and cxx["backend"]
    assert set(pfc.compile_flags()) <= set(inputs["flags"])
    assert any(f.startswith("-Wl,-rpath,") for f in inputs["flags"])
    assert inputs["lammps_version"] == pfc.lammps_version_string() and inputs["lammps_wheel"] == pfc.lammps_version()
    k0 = pfc.plugin_key()

    def key_with(attr, value):
        with monkeypatch.context() as m:
            m.setattr(cache, attr, value)
            return pfc.plugin_key()

    wrapper = tmp_path / "mpicxx"                 # another compiler: same wrapper, another path
    wrapper.write_text(f"#!/bin/sh\nexec {pfc.find_compiler()} \"$@\"\n")
    wrapper.chmod(0o755)
    with monkeypatch.context() as m:
        m.setenv("HMADEM_MPICXX", str(wrapper))
        k_cxx = pfc.plugin_key()
    keys = {k0, k_cxx,
            key_with("compiler_identity", lambda c: {**cxx, "version": "c++ 13.1"}),
            key_with("CXXFLAGS", cache.CXXFLAGS + ("-g",)),
            key_with("lammps_version", lambda: "2026.1.1.0.0"),
            key_with("lammps_version_string", lambda: "1 Jan 2026"),
            key_with("source_hash", lambda: "0" * 64)}
    assert len(keys) == 7


def test_cpu_flags_follow_the_cpu_and_are_in_the_key(in_cache, monkeypatch):
    """-mavx2/-mfma only on a CPU with avx2 and fma, or never with HMADEM_PLUGIN_PORTABLE;
    the key and the record name the features, so an older CPU gets its own build."""
    monkeypatch.setattr(cache, "cpu_features", lambda: frozenset({"sse2"}))
    old = pfc.key_inputs()
    assert "-mavx2" not in old["flags"] and old["cpu_features"] == []
    monkeypatch.setattr(cache, "cpu_features", lambda: frozenset({"avx2", "fma", "sse2"}))
    new = pfc.key_inputs()
    assert {"-mavx2", "-mfma"} <= set(new["flags"]) and new["cpu_features"] == ["avx2", "fma"]
    assert cache.key_of(old) != cache.key_of(new)
    monkeypatch.setenv("HMADEM_PLUGIN_PORTABLE", "1")
    assert pfc.key_inputs() == old


def test_build_for_missing_cpu_features_is_never_loaded(in_cache, monkeypatch):
    """A cache copied from an AVX2 machine, loaded by path on a CPU without AVX2: refused."""
    rec = pfc.plugin_record(in_cache)
    if not rec["cpu_features"]:
        pytest.skip("this CPU has no avx2/fma: the build is portable")
    monkeypatch.setattr(cache, "cpu_features", lambda: frozenset({"sse2"}))
    with pytest.raises(EngineError, match=r"built for CPU features avx2, fma this CPU lacks") as exc:
        pfc.plugin_load_command(in_cache)
    assert "\n" not in str(exc.value)


def test_plugin_record_names_the_lammps_it_was_compiled_against(in_cache):
    """-DHMADEM_LAMMPS_VERSION is the version `lmp -h` prints; loading the plugin gives no
    version-mismatch line (LAMMPS compares the record's version with its own)."""
    from hmadem.lmp.engine import lmp_executable

    ver = pfc.lammps_version_string()
    head = subprocess.run([lmp_executable(), "-h"], capture_output=True, text=True).stdout
    assert f"Simulator - {ver}" in head
    assert f'-DHMADEM_LAMMPS_VERSION="{ver}"' in pfc.key_inputs()["flags"]
    out = subprocess.run([lmp_executable(), "-nocite", "-log", "none"], input=pfc.plugin_load_command() + "\n",
                         capture_output=True, text=True, env=cache.child_env()).stdout
    assert "Loading plugin: hmadem" in out and "compiled for LAMMPS version" not in out
    if "HMADEM_LAMMPS_VERSION" in (cache.source_dir() / "pfc_breaks.cpp").read_text():
        assert ver.encode() in in_cache.read_bytes()     # the record holds the string itself


def test_doctor_json_shows_the_verified_plugin(built):
    env = {**os.environ, "HMADEM_CACHE": str(built[1])}
    res = subprocess.run([str(Path(sys.executable).parent / "hmadem"), "doctor", "--json"], capture_output=True,
                         text=True, env=env, timeout=600)
    pl = json.loads(res.stdout)["plugin"]
    assert pl["verified"] is True and pl["path"] == str(built[0]) == pl["plugin"]
    assert pl["sha256"] == hashlib.sha256(built[0].read_bytes()).hexdigest()
    assert pl["key"] in built[0].name and pl["key_inputs"]["compiler"]["version"]
    assert pl["lammps_version"] == pfc.lammps_version_string() and pl["ok"] is True
