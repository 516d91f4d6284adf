"""Running sweep points: the point runner and the executors.

:func:`run_point` does one point through the public API of the other stages (section
-> phase map -> assembly -> model folder -> virtual test -> results). The executors
run many points, each in its own process (``python -m hmadem.sweep.worker``), so a
crash or a SIGKILL of one run costs that run only:

- :func:`run_sweep` with the local pool (default): ``workers`` threads, each starting
  one worker process at a time; ``workers x ranks_per_run`` should not exceed the
  cores (default: ``cores // ranks_per_run`` workers).
- :func:`run_sweep` with ``scheduler="tcp://..."`` (an existing Dask cluster whose
  workers see the same sweep folder) or ``dask_local=True`` (a LocalCluster of
  ``workers`` single-threaded worker processes started for the run): each point is a
  Dask task that starts the same worker process and returns its outcome.

Points already done are skipped; failed ones are retried unless ``retry_failed`` is
off; a failing point is recorded with its error while the others go on.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from ..errors import HmademError, InputError
from ..lmp.folder import ModelFolder
from ..safety import check_path
from .spec import PointConfig, Sweep, dataclass_kwargs, load_spec
from .store import Store, StatusReport, status

__all__ = [
    "run_point",
    "run_sweep",
    "launch_point",
    "plan_pool",
    "SweepReport",
    "synth_params",
    "protocol_options_class",
    "mixture_from_config",
    "micro_from_config",
]

#: run-option fields of the protocol's options class that a sweep point sets itself
PROTOCOL_OPTION_SKIP: tuple[str, ...] = ("rate_m_s", "progress")


# ---------------------------------------------------------------- adapters


def synth_params(fraction: float, seed: int, width_mm: float | None, height_mm: float | None,
                 diameter_mm: float | None, options: Mapping[str, Any]):
    """The :class:`hmadem.image.synth.SynthParams` of a synthetic section."""
    from ..image.synth import SynthParams

    opts = dataclass_kwargs(SynthParams, {k: v for k, v in options.items() if k != "gradation"})
    size = ({"diameter_mm": diameter_mm} if diameter_mm is not None
            else {"width_mm": width_mm, "height_mm": height_mm})
    return SynthParams(target_fraction=fraction, seed=seed, **size, **opts)


def protocol_options_class(protocol: str):
    """The options dataclass of a point's ``[run]`` table: the driver's
    :class:`hmadem.lmp.driver.RunSettings` (``rate_m_s`` comes from the point's
    ``loading_rate_m_s``; ``progress`` is not a parameter)."""
    from ..lmp.driver import RunSettings

    return RunSettings


def mixture_from_config(config: PointConfig):
    """The :class:`~hmadem.materials.Mixture` of a point, from its material snapshot."""
    from ..materials import Interface, Material, Mixture

    def material(d: Mapping[str, Any]) -> Material:
        return Material(
            name=d["name"], kind=d["kind"], elastic_modulus=float(d["elastic_modulus_pa"]),
            poisson_ratio=float(d["poisson_ratio"]),
            tensile_strength=float(d["tensile_strength_pa"]),
            compressive_strength=float(d["compressive_strength_pa"]),
            density=float(d["density_kg_m3"]),
            shear_strength=None if d.get("shear_strength_pa") is None else float(d["shear_strength_pa"]),
            friction_angle=None if d.get("friction_angle_deg") is None else float(d["friction_angle_deg"]),
            cnf_percent=float(d.get("cnf_percent", 0.0)), source=str(d.get("source", "")),
        )

    m = config.materials
    itf = m["interface"]
    return Mixture(config.mixture, material(m["aggregate"]), material(m["matrix"]),
                   Interface(itf["name"], itf["aggregate"], itf["matrix"],
                             float(itf["bond_strength_pa"]), str(itf.get("source", ""))))


def micro_from_config(config: PointConfig):
    """Eqs. 9-17 for the point, then its stiffness and strength multipliers applied."""
    from ..micro import MicroOptions, mixture_micro
    from ..units import MM

    opts = MicroOptions(radius=config.radius_mm * MM, thickness=config.thickness_m,
                        **dict(config.micro))
    micro = mixture_micro(mixture_from_config(config), opts)
    k, s = config.stiffness_multiplier, config.strength_multiplier
    if k == 1.0 and s == 1.0:
        return micro

    def phase(p):
        return replace(p, kn=p.kn * k, ks=p.ks * k, sn=p.sn * s, ss=p.ss * s)

    itf = micro.interface
    itf = replace(itf, kpn=itf.kpn * k, kps=itf.kps * k, kn_contact=itf.kn_contact * k,
                  ks_contact=itf.ks_contact * k, sigma_pt=itf.sigma_pt * s,
                  tau_po=itf.tau_po * s)
    return replace(micro, aggregate=phase(micro.aggregate), matrix=phase(micro.matrix),
                   interface=itf)


def runner_ready() -> bool:
    """Whether the protocol driver that :func:`run_point` calls is importable."""
    try:
        from ..lmp import driver  # noqa: F401
        from ..post import summary  # noqa: F401
    except ImportError:
        return False
    return True


# ---------------------------------------------------------------- one point


def section_labels(config: PointConfig):
    """(labels, m_per_px, window_m or None, info) of the point's section.

    ``info`` holds ``v_i``: the aggregate area fraction of the section the model is
    built from (the synthetic truth, or the segmented image's), the paper's V_i.
    """
    from ..units import MM

    sec = config.section
    if sec.source == "synthetic":
        if sec.fraction == 0.0:
            return None, None, None, {"v_i": 0.0, "source": "synthetic", "n_aggregates": 0}
        from ..image.synth import synthesize

        params = synth_params(sec.fraction, sec.seed, sec.width_mm, sec.height_mm,
                              sec.diameter_mm, sec.options)
        s = synthesize(params)
        info = s.to_dict()
        info.pop("params", None)
        return s.labels, s.m_per_px, None, {"v_i": float(s.true_fraction), "source": "synthetic",
                                            **info}
    from ..image.io import crop_window, file_sha256, read_section
    from ..image.segment import SegmentParams, segment

    if file_sha256(sec.path) != sec.sha256:
        raise InputError(f"run_point(): image {sec.path} changed since the sweep was "
                         f"specified (sha256 {sec.sha256[:12]}...); load the spec again")
    image = read_section(sec.path)
    m_per_px = sec.mm_per_px * MM
    if sec.window is not None:
        image = crop_window(image, m_per_px, *sec.window)
    seg = dict(sec.segment)
    pm = segment(image, m_per_px, SegmentParams(**dataclass_kwargs(SegmentParams, seg)))
    return pm.labels, m_per_px, None, {"v_i": float(pm.aggregate_fraction), "source": "image",
                                       "path": sec.path, "sha256": sec.sha256}


def build_assembly(config: PointConfig, micro):
    """The point's disk assembly (and the section info with V_i)."""
    from ..assembly import build
    from ..units import MM

    labels, m_per_px, window, info = section_labels(config)
    shape = "disk" if config.protocol == "idt" else "rect"
    density = build.density_from_micro(micro)
    r = config.radius_mm * MM
    if labels is None:  # fraction 0: all matrix
        sec = config.section
        if shape == "disk" or sec.diameter_mm is not None:
            asm = build.single_phase_disk("matrix", (sec.diameter_mm or sec.width_mm) * MM, r,
                                          thickness=config.thickness_m, density=density)
        else:
            asm = build.single_phase("matrix", sec.width_mm * MM, sec.height_mm * MM, r,
                                     thickness=config.thickness_m, density=density)
    else:
        asm = build.assemble(labels, m_per_px, radius=r, shape=shape, window=window,
                             thickness=config.thickness_m, density=density)
    info["v_i_disks"] = float(asm.meta.get("aggregate_fraction", float("nan")))
    info["n_disks"] = int(asm.n_atoms)
    info["n_bonds"] = int(asm.n_bonds)
    return asm, info


#: files of a point's output folder that belong to the model build, not the run
_BUILD_FILES = ("model", "section.json", "model_manifest.json")


def _model_digest(model_dir: Path) -> dict[str, str] | None:
    """SHA-256 of each model file (:data:`hmadem.lmp.folder.MODEL_FILES`), None if one
    is missing or the folder does not open."""
    try:
        return ModelFolder(model_dir).file_hashes()
    except (InputError, OSError):
        return None


def _model_intact(out: Path) -> bool:
    """Whether the point's model folder is the one built for it: every file present
    and as the manifest written at build time records it (a resumed sweep must not run
    a model changed since)."""
    import json

    try:
        manifest = json.loads((out / "model_manifest.json").read_text("utf-8"))
        json.loads((out / "section.json").read_text("utf-8"))
    except (OSError, ValueError):
        return False
    digest = _model_digest(out / "model")
    return digest is not None and manifest == digest


def _outputs(workdir: str | os.PathLike) -> Path:
    workdir = Path(check_path(str(Path(workdir).resolve()), "run_point(): workdir"))
    return workdir / "outputs"


def prepare_point(config: PointConfig, workdir: str | os.PathLike, *,
                  resume: bool = True) -> dict[str, Any]:
    """The part of a point done by one process: the section and the model folder
    (reused when an earlier attempt left them complete) and whether the run resumes.

    Returns the plan that :func:`execute_plan` runs (on every MPI rank).
    """
    import json

    from ..io import write_json

    if not isinstance(config, PointConfig):
        raise InputError(f"run_point(): config must be a PointConfig, got {type(config).__name__}")
    out = _outputs(workdir)
    out.mkdir(parents=True, exist_ok=True)
    model_dir = out / "model"
    section_json = out / "section.json"
    if _model_intact(out):
        info = json.loads(section_json.read_text("utf-8"))
    else:
        if model_dir.exists():
            print(f"hmadem sweep: the model in {model_dir} is incomplete or changed since it "
                  "was built; building it again", file=sys.stderr, flush=True)
        resume = False  # a run on another model cannot be continued
        micro = micro_from_config(config)
        asm, info = build_assembly(config, micro)
        _write_model(model_dir, asm, micro, config)
        write_json(section_json, info)
        write_json(out / "model_manifest.json", _model_digest(model_dir))
    can_resume = resume and _resumable(out)
    if not can_resume:  # a broken earlier run without a checkpoint: start it afresh
        _clear_run(out)
    return {"run_dir": str(out), "model_dir": str(model_dir), "resume": bool(can_resume),
            "section": info}


def _resumable(run_dir: Path) -> bool:
    import re

    return (run_dir / "run.json").is_file() and any(
        re.fullmatch(r"restart\.\d+", f.name) for f in run_dir.glob("restart.*"))


def execute_plan(config: PointConfig, plan: dict[str, Any]) -> Any:
    """Run the point's virtual test as planned (every MPI rank calls this).

    A resumed run that fails is run once more from the start (a checkpoint is an
    optimisation, not a result): ``plan["resume_failed"]`` then holds the error.
    """
    from ..lmp import driver

    settings = driver.RunSettings(rate_m_s=config.loading_rate_m_s, progress=False,
                                  **dataclass_kwargs(driver.RunSettings, config.run))
    test = protocol_function(config.protocol)
    if test is None:  # no hmadem.protocols function: the driver, summarised in finish_point
        test = lambda model_dir, run_dir, settings, **kw: driver.run_protocol(  # noqa: E731
            config.protocol, model_dir, run_dir, settings, **kw)
    run = lambda resume: test(plan["model_dir"], plan["run_dir"], settings,  # noqa: E731
                              resume=resume, overwrite=True)
    if not plan["resume"]:
        return run(False)
    try:
        return run(True)
    except HmademError as exc:
        plan["resume_failed"] = f"{type(exc).__name__}: {str(exc).splitlines()[0]}"
        print(f"hmadem sweep: resuming {plan['run_dir']} failed ({plan['resume_failed']}); "
              "running it again from the start", file=sys.stderr, flush=True)
        if driver.mpi_rank() == 0:
            _clear_run(Path(plan["run_dir"]))
        return run(False)


def _clear_run(out: Path) -> None:
    import shutil

    for f in out.iterdir():
        if f.name not in _BUILD_FILES:
            shutil.rmtree(f) if f.is_dir() else f.unlink()


def protocol_function(protocol: str):
    """The virtual test ``protocol`` of :mod:`hmadem.protocols` (the function of that
    name in the module of that name, e.g. ``hmadem.protocols.uniaxial.uniaxial``), or
    None when hmadem.protocols does not provide it."""
    import importlib

    try:
        mod = importlib.import_module(f"{__package__.rsplit('.', 1)[0]}.protocols.{protocol}")
    except ImportError:
        return None
    fn = getattr(mod, protocol, None)
    return fn if callable(fn) else None


def finish_point(config: PointConfig, plan: Mapping[str, Any], record: Any = None) -> dict[str, Any]:
    """The run's headline numbers in ``results.json`` (the protocol's, or
    :func:`hmadem.post.summary.summarize_run`'s when the driver ran alone) with the
    point's V_i, counts and resume facts added; returns the scalar ones (one process)."""
    import json

    from ..io import write_json

    out = Path(plan["run_dir"])
    if hasattr(record, "to_dict"):  # a hmadem.protocols result, written by the protocol
        res = json.loads((out / "results.json").read_text("utf-8"))
    else:
        from ..post.summary import summarize_run

        res = summarize_run(out)
        info_rec = getattr(record, "info", {}) or {}
        for k in ("stopped_by", "steps", "run_time_s", "dt_s", "nprocs"):
            if k in info_rec:
                res.setdefault(k, info_rec[k])
    info = plan["section"]
    res.update({"v_i": info["v_i"], "v_i_disks": info.get("v_i_disks"),
                "n_disks": info.get("n_disks"), "n_bonds": info.get("n_bonds"),
                "sweep_point": config.id})
    res["resumed"] = bool(plan["resume"]) and not plan.get("resume_failed")
    if plan.get("resume_failed"):
        res["resume_failed"] = True  # resuming raised; the run was repeated from the start
        res["resume_error"] = plan["resume_failed"]
    res.pop("path", None)
    write_json(out / "results.json", res)
    return {k: v for k, v in res.items()
            if (isinstance(v, (int, float, bool)) or v is None
                or (isinstance(v, str) and len(v) <= 80))}


def run_point(config: PointConfig, workdir: str | os.PathLike, *, ranks: int = 1,
              resume: bool = True) -> dict[str, Any]:
    """Run one sweep point in ``workdir``; returns its summary (V_i, counts, results).

    The pipeline, through the other stages' public API: the section
    (:func:`hmadem.image.synth.synthesize`, or :func:`hmadem.image.io.read_section`
    + :func:`hmadem.image.segment.segment`) -> :func:`hmadem.assembly.build.assemble`
    -> :func:`hmadem.lmp.folder.write_model` -> the virtual test
    (:func:`hmadem.lmp.driver.run_protocol`) -> :func:`hmadem.post.summary.summarize_run`.
    ``workdir/outputs/`` becomes a complete run folder (run.json, timeseries.csv,
    log.lammps, results.json, section.json, model/), which the store publishes. With
    ``resume`` a run broken off after a checkpoint continues from it. ``ranks`` > 1
    is handled by the worker (``mpirun``); here it must be the ranks this process
    runs with.
    """
    plan = prepare_point(config, workdir, resume=resume)
    record = execute_plan(config, plan)
    return finish_point(config, plan, record)


def paper_point(config: PointConfig, workdir: str | os.PathLike, *, ranks: int = 1,
                resume: bool = True) -> dict[str, Any]:
    """A stand-in runner: the paper's regressions instead of a LAMMPS run.

    Builds the section as :func:`run_point` does (so V_i is the real one) but, instead
    of a virtual test, evaluates Eq. 18 (``modulus_pa``) and Eq. 21
    (``peak_stress_pa``) at the point's E*_AM, V_i and % CNF, writing results.json.
    For dry runs of a spec (``hmadem sweep run --dry-run``) and to check the
    collect -> refit chain, which must then return the paper's coefficients.
    """
    from ..correction import modulus_eq18, strength_eq21
    from ..io import write_json
    from ..units import MPA

    workdir = Path(check_path(str(Path(workdir).resolve()), "paper_point(): workdir"))
    out = workdir / "outputs"
    out.mkdir(parents=True, exist_ok=True)
    _, _, _, info = section_labels(config)
    v_i = float(info["v_i"])
    e_am = config.e_am_mpa * MPA
    results = {
        "protocol": config.protocol,
        "runner": "paper_point (Eqs. 18 and 21, no LAMMPS run)",
        "v_i": v_i,
        "modulus_pa": float(modulus_eq18(e_am, v_i)),
        "peak_stress_pa": float(strength_eq21(e_am, v_i, config.cnf_percent)) if v_i > 0 else None,
    }
    write_json(out / "section.json", info)
    write_json(out / "results.json", results)
    return {k: v for k, v in results.items() if k != "runner"}


def _write_model(model_dir: Path, asm, micro, config: PointConfig) -> None:
    import shutil

    from ..lmp.coeffs import CoeffOptions
    from ..lmp.folder import write_model

    shutil.rmtree(model_dir, ignore_errors=True)
    write_model(model_dir, asm, micro, {"sweep_point": config.id, "config": config.to_dict()},
           mixture=mixture_from_config(config),
           coeff_options=CoeffOptions(**dataclass_kwargs(CoeffOptions, config.coeffs)),
           figure=False)


# ---------------------------------------------------------------- executors


def cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def plan_pool(workers: int | None = None, ranks_per_run: int = 1,
              cores: int | None = None) -> tuple[int, int]:
    """(workers, ranks per run) fitting ``cores`` (default: this machine's): with no
    ``workers`` given, ``max(1, cores // ranks_per_run)``."""
    cores = cpu_count() if cores is None else int(cores)
    if isinstance(ranks_per_run, bool) or not isinstance(ranks_per_run, int) or ranks_per_run < 1:
        raise InputError(f"plan_pool(): ranks_per_run must be an integer >= 1, got {ranks_per_run!r}")
    if workers is None:
        workers = max(1, cores // ranks_per_run)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InputError(f"plan_pool(): workers must be an integer >= 1, got {workers!r}")
    return workers, ranks_per_run


def _signal_name(code: int) -> str:
    try:
        return signal.Signals(-code).name
    except ValueError:
        return f"signal {-code}"


def launch_point(root: str, point_id: str, ranks: int = 1, retry_failed: bool = True,
                 resume: bool = True, python: str | None = None,
                 timeout: float | None = None, runner: str | None = None) -> dict[str, Any]:
    """Run one point in a fresh worker process and wait; returns its outcome.

    The worker's output goes to ``points/<id>/worker.log``. If the worker dies without
    recording an outcome (a signal, a crash, a timeout) the point is recorded failed
    with that cause. This is the task the local pool and Dask both run.
    """
    store = Store(root)
    pdir = store.point_dir(point_id)
    cmd = [python or sys.executable, "-m", "hmadem.sweep.worker", str(store.root), point_id,
           "--ranks", str(int(ranks))]
    token = None
    if ranks > 1:
        import uuid

        from ..lmp.engine import mpirun_executable

        token = uuid.uuid4().hex
        cmd = [mpirun_executable(), "-np", str(int(ranks))] + cmd + ["--launch-token", token]
    if not retry_failed:
        cmd.append("--no-retry-failed")
    if not resume:
        cmd.append("--no-resume")
    if runner:
        cmd += ["--runner", runner]
    t0 = time.time()
    timed_out = False
    with open(pdir / "worker.log", "ab") as log:
        log.write(f"--- {time.strftime('%Y-%m-%dT%H:%M:%S')} {' '.join(cmd)}\n".encode())
        log.flush()
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL)
        try:
            code = proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            code = proc.wait()
            timed_out = True
        except BaseException:
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            raise
    if token is not None:  # the ranks' handshake files
        for suffix in (".json", ".end"):
            (pdir / f".mpi-{token}{suffix}").unlink(missing_ok=True)
    from .worker import EXIT_DONE, EXIT_FAILED, EXIT_SKIPPED

    outcome = {EXIT_DONE: "done", EXIT_FAILED: "failed", EXIT_SKIPPED: "skipped"}.get(code)
    if outcome is None:
        # died without recording an outcome (or gave the point back when interrupted)
        how = (f"worker process {proc.pid} was killed by {_signal_name(code)}" if code < 0 else
               f"worker process {proc.pid} exited with code {code}: {_tail(pdir / 'worker.log')}")
        if timed_out:
            how = f"worker process {proc.pid} timed out after {timeout:g} s and was killed"
        # under mpirun the marker holds rank 0's pid, not the launcher's
        owner = proc.pid if ranks == 1 else None
        outcome = "killed" if store.mark_killed(point_id, owner, how) else "interrupted"
    st = store.state(point_id)
    return {"id": point_id, "outcome": outcome, "state": st.state, "returncode": code,
            "elapsed_s": round(time.time() - t0, 3),
            "error": (st.failed or {}).get("error", "") if st.state == "failed" else ""}


def _tail(path: Path, n: int = 1500) -> str:
    try:
        data = path.read_bytes()[-n:]
    except OSError:
        return ""
    return data.decode("utf-8", "replace").strip()


@dataclass
class SweepReport:
    """What a :func:`run_sweep` call did, and the folder's status after it."""

    root: str
    ids: list[str]
    ran: dict[str, dict[str, Any]] = field(default_factory=dict)
    skipped: list[str] = field(default_factory=list)
    elapsed_s: float = 0.0
    executor: str = "local"
    workers: int = 1
    ranks_per_run: int = 1
    status: StatusReport | None = None

    @property
    def failed(self) -> dict[str, str]:
        return {i: r.get("error", "") for i, r in self.ran.items() if r.get("state") == "failed"}

    @property
    def interrupted(self) -> list[str]:
        """Points whose worker ended without running them (still pending)."""
        return [i for i, r in self.ran.items()
                if r.get("state") not in ("done", "failed")]

    def summary(self) -> str:
        n_ok = sum(1 for r in self.ran.values() if r.get("state") == "done")
        n_int = len(self.interrupted)
        s = (f"{len(self.ids)} points: ran {len(self.ran)} ({n_ok} done, {len(self.failed)} "
             f"failed{f', {n_int} interrupted and still pending' if n_int else ''}), "
             f"skipped {len(self.skipped)} in {self.elapsed_s:.1f} s "
             f"[{self.executor}: {self.workers} worker(s) x {self.ranks_per_run} rank(s)]")
        if self.status is not None:
            s += "\n" + self.status.summary()
        return s


def run_sweep(spec: Sweep | str | os.PathLike, out: str | os.PathLike | None = None, *,
              workers: int | None = None, ranks_per_run: int = 1,
              scheduler: str | None = None, dask_local: bool = False,
              retry_failed: bool = True, resume: bool = True, progress: bool = True,
              timeout: float | None = None, runner: str | None = None,
              on_result: Callable[[dict[str, Any]], None] | None = None) -> SweepReport:
    """Run every point of ``spec`` (a :class:`Sweep` or a spec path) not done yet into
    the sweep folder ``out`` (default: the spec's ``output``).

    workers: parallel runs (default: cores // ranks_per_run). ranks_per_run: MPI ranks of
    each LAMMPS run. scheduler: a Dask scheduler address; dask_local: start a Dask
    LocalCluster (``workers`` processes) for this call. timeout: seconds per point.
    runner: ``module:function`` to run each point instead of :func:`run_point` (same
    signature; e.g. a cheaper stand-in for testing the machinery).
    on_result: called with each point's outcome as it arrives.
    """
    t0 = time.time()
    sweep = spec if isinstance(spec, Sweep) else load_spec(spec)
    if out is None:
        if sweep.output is None:
            raise InputError("run_sweep(): out must be given (the spec has no output folder)")
        out = sweep.output
    if scheduler is not None and dask_local:
        raise InputError("run_sweep(): give scheduler or dask_local, not both")
    workers, ranks = plan_pool(workers, ranks_per_run)
    if ranks > 1:
        _check_mpi(ranks)
    store = Store(out)
    made = not store.root.exists()
    try:
        ids = store.init(sweep)
    except BaseException:
        if made:  # a sweep folder that could not even be set up is not left half made
            import shutil

            shutil.rmtree(store.root, ignore_errors=True)
        raise
    _check_runner(store, ids, runner)
    todo, skipped = [], []
    for pid in ids:
        st = store.state(pid).state
        if st == "done" or st == "running" or (st == "failed" and not retry_failed):
            skipped.append(pid)
        else:
            todo.append(pid)
    report = SweepReport(str(store.root), ids, skipped=skipped, workers=workers,
                         ranks_per_run=ranks,
                         executor="dask" if (scheduler or dask_local) else "local")
    if todo:
        kwargs = dict(ranks=ranks, retry_failed=retry_failed, resume=resume, timeout=timeout,
                      runner=runner)
        bar = _progress(len(todo), sweep.name, progress)

        def arrived(res: dict[str, Any]) -> None:
            report.ran[res["id"]] = res
            if res.get("outcome") == "skipped":
                report.skipped.append(res["id"])
                report.ran.pop(res["id"])
            bar.update(1)
            n_fail = sum(1 for r in report.ran.values() if r.get("state") == "failed")
            bar.set_postfix(done=len(report.ran) - n_fail, failed=n_fail, refresh=False)
            if on_result is not None:
                on_result(res)

        try:
            if report.executor == "dask":
                _run_dask(str(store.root), todo, arrived, scheduler=scheduler, workers=workers,
                          **kwargs)
            else:
                _run_local(str(store.root), todo, arrived, workers=workers, **kwargs)
        finally:
            bar.close()
    report.elapsed_s = round(time.time() - t0, 3)
    report.status = status(store.root, ids)
    return report


def _check_runner(store: Store, ids: Sequence[str], runner: str | None) -> None:
    """Refuse to mix runners in one sweep folder: the done points of a dry run would
    be skipped by a real run (and collected as its results), and the other way round."""
    from .store import DEFAULT_RUNNER, DRY_RUNNER, runner_of

    want = runner or DEFAULT_RUNNER
    other = {}
    for pid in ids:
        st = store.state(pid)
        if st.state == "done" and runner_of(st.done) != want:
            other.setdefault(runner_of(st.done), []).append(pid)
    if other:
        by, pids = next(iter(other.items()))
        kind = "a dry run (--dry-run: Eqs. 18/21, no LAMMPS)" if by == DRY_RUNNER else f"runner {by}"
        n = sum(len(v) for v in other.values())
        raise InputError(
            f"run_sweep(): {store.root} holds {n} point(s) done by {kind}, e.g. {pids[0]}; "
            f"this run ({'a dry run' if want == DRY_RUNNER else want}) would skip them and "
            "collect would mix the two: use another sweep folder, or remove "
            "points/<id>/result of those points")


def _progress(total: int, name: str, enabled: bool):
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=f"sweep {name}", unit="pt", disable=not enabled,
                dynamic_ncols=True)


def _run_local(root: str, todo: Sequence[str], arrived: Callable[[dict[str, Any]], None], *,
               workers: int, **kwargs: Any) -> None:
    from concurrent.futures import ThreadPoolExecutor, as_completed

    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="hmadem-sweep") as pool:
        futures = {pool.submit(launch_point, root, pid, **kwargs): pid for pid in todo}
        try:
            for fut in as_completed(futures):
                arrived(_outcome(fut, futures[fut], root))
        except BaseException:
            for f in futures:
                f.cancel()
            raise


def _outcome(fut, pid: str, root: str) -> dict[str, Any]:
    try:
        return fut.result()
    except HmademError:
        raise
    except Exception as exc:  # the launcher itself broke (not the run): record it
        Store(root)._write_failed(pid, f"{type(exc).__name__}: {exc}", "", None)
        return {"id": pid, "outcome": "failed", "state": "failed", "error": str(exc)}


def _run_dask(root: str, todo: Sequence[str], arrived: Callable[[dict[str, Any]], None], *,
              scheduler: str | None, workers: int, **kwargs: Any) -> None:
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError as exc:  # pragma: no cover - a dependency
        raise HmademError("run_sweep(): Dask distributed is not installed: pip install "
                          "'dask[distributed]'") from exc
    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=40)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        import uuid

        tag = uuid.uuid4().hex[:8]
        futures = {client.submit(launch_point, root, pid, key=f"hmadem-point-{pid}-{tag}",
                                 pure=False, retries=0, **kwargs): pid for pid in todo}
        for fut in as_completed(list(futures)):
            arrived(_outcome(fut, futures[fut], root))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _check_mpi(ranks: int) -> None:
    """ranks_per_run > 1: the driver runs under ``mpirun -np R python`` (every rank the
    same Python, rank 0 writing files); mpirun must be there."""
    from ..lmp.engine import mpirun_executable

    mpirun_executable()
