#!/usr/bin/env python3
"""Time MuJoCo's mj_step on an MJCF model, for side-by-side benchmarks.

Prints exactly one JSON line on stdout; all diagnostics go to stderr.

Two measurements, both starting every repeat from the same state (the state
reached after --warmup steps from qpos0):

* rollout: `mujoco.rollout.Rollout(nthread=0).rollout(..., skip_checks=True)`
  runs the nstep loop in C++ on the calling thread (mj_step + mj_getState +
  sensordata copy per step), so Python call overhead is paid once per repeat,
  not per step. This is the figure to compare against a native engine.
* batch (when `mujoco.batch` exists, MuJoCo >= 4): `Batch(m, nsim=1,
  nthread=1, persistent=True).step(nstep=N)`, N plain mj_step calls in C++
  with no per-step state recording. Reported as extra keys.
* pyloop: `for _ in range(N): mujoco.mj_step(m, d)` -- includes the Python
  interpreter and binding overhead per step; for reference only.

With --ctrl FILE (raw little-endian float64, one row of nu controls per step,
at least warmup + repeats * steps rows) the model follows that control
sequence: the warm-up takes the first rows, and the repeats run on, each from
the state the previous one ended in, over the rows that follow (a scripted
work cycle goes on as in the engine it was recorded from). Batch is skipped
then (it has no per-step controls).
"""

import argparse
import json
import math
import statistics
import sys
import time

import numpy as np
import mujoco
from mujoco import rollout as mj_rollout


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def json_safe(x):
    """NaN/inf are not JSON: map them to null so strict parsers (serde_json) accept the line."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: json_safe(v) for k, v in x.items()}
    return x


def enum_name(enum_type, value):
    try:
        return enum_type(int(value)).name
    except Exception:  # pragma: no cover - enum naming is best effort
        return str(int(value))


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mjcf", help="path to the MJCF (.xml) model")
    ap.add_argument("--steps", type=int, default=20000, help="steps per repeat")
    ap.add_argument("--repeats", type=int, default=5, help="timed repeats per method")
    ap.add_argument("--warmup", type=int, default=1000,
                    help="steps run before timing; their end state is the start of every repeat")
    ap.add_argument("--disable-contact", action="store_true",
                    help="set mjDSBL_CONTACT (skip collision detection entirely)")
    ap.add_argument("--ctrl", metavar="FILE",
                    help="per-step controls, raw float64 rows of nu values (see above)")
    args = ap.parse_args()
    if args.steps <= 0 or args.repeats <= 0 or args.warmup < 0:
        ap.error("--steps and --repeats must be > 0, --warmup >= 0")

    # MuJoCo 4 also appends every warning to ./MUJOCO_LOG.TXT by default; keep
    # them on stderr only so a harness run does not litter its working dir.
    if hasattr(mujoco, "MjLogConfig"):
        try:
            cfg = mujoco.MjLogConfig.get()
            cfg.logto_file = False
            cfg.set()
        except Exception as e:  # pragma: no cover
            log(f"could not disable MUJOCO_LOG.TXT: {e!r}")

    m = mujoco.MjModel.from_xml_path(args.mjcf)
    if args.disable_contact:
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    d = mujoco.MjData(m)
    ctrl_seq = None
    if args.ctrl:
        if m.nu == 0:
            ap.error("--ctrl given but the model has no actuators")
        raw = np.fromfile(args.ctrl, dtype="<f8")
        if raw.size % m.nu:
            ap.error(f"--ctrl {args.ctrl}: {raw.size} values are not rows of nu = {m.nu}")
        ctrl_seq = raw.reshape(-1, m.nu)
        need = args.warmup + args.repeats * args.steps
        if ctrl_seq.shape[0] < need:
            ap.error(f"--ctrl {args.ctrl}: {ctrl_seq.shape[0]} rows, warmup + repeats * steps "
                     f"needs {need}")
    log(f"mujoco {mujoco.__version__}: nq={m.nq} nv={m.nv} nbody={m.nbody} neq={m.neq} "
        f"integrator={enum_name(mujoco.mjtIntegrator, m.opt.integrator)} dt={m.opt.timestep}")

    # ---- warmup from qpos0, capture the common start state -----------------
    mujoco.mj_resetData(m, d)
    mujoco.mj_forward(m, d)
    for i in range(args.warmup):
        if ctrl_seq is not None:
            d.ctrl[:] = ctrl_seq[i]
        mujoco.mj_step(m, d)
    spec = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
    nstate = mujoco.mj_stateSize(m, spec)
    state0 = np.empty(nstate, dtype=np.float64)
    mujoco.mj_getState(m, d, state0, spec)
    warm0 = d.qacc_warmstart.copy()

    def restore():
        mujoco.mj_setState(m, d, state0, spec)
        d.qacc_warmstart[:] = warm0
        d.ctrl[:] = 0.0

    # ---- rollout (C++ loop) -------------------------------------------------
    n = args.steps
    init = np.ascontiguousarray(state0.reshape(1, nstate))
    initw = np.ascontiguousarray(warm0.reshape(1, m.nv))
    st_out = np.empty((1, n, nstate), dtype=np.float64)
    sd_out = np.empty((1, n, m.nsensordata), dtype=np.float64)
    ctrl = np.zeros((1, n, m.nu), dtype=np.float64) if m.nu > 0 else None
    roll_times = []

    def segment(r):
        """Controls of timed repeat r (a run-on sequence), or the constant zeros."""
        if ctrl_seq is None:
            return ctrl
        a = args.warmup + r * n
        return np.ascontiguousarray(ctrl_seq[a:a + n].reshape(1, n, m.nu))

    with mj_rollout.Rollout(nthread=0) as ro:
        # one untimed call to validate shapes (skip_checks=False) and warm caches
        ro.rollout(m, d, init, segment(0), nstep=n, initial_warmstart=initw,
                   state=st_out, sensordata=sd_out)
        start, startw = init, initw
        for r in range(args.repeats):
            seg = segment(r)
            t0 = time.perf_counter_ns()
            ro.rollout([m], [d], start, seg, nstep=n, initial_warmstart=startw,
                       state=st_out, sensordata=sd_out, skip_checks=True)
            roll_times.append((time.perf_counter_ns() - t0) / 1e3 / n)
            if ctrl_seq is not None:
                # Run on: the next repeat starts where this one ended; the rollout's
                # data holds the last step's warm start.
                start = np.ascontiguousarray(st_out[0, -1].reshape(1, nstate))
                startw = np.ascontiguousarray(d.qacc_warmstart.reshape(1, m.nv))
    roll_final_qpos = st_out[0, -1, 1:1 + m.nq].copy()  # FULLPHYSICS = [time, qpos, ...]
    log("rollout us/step:", ["%.3f" % x for x in roll_times])

    # ---- mujoco.batch (C++ loop, no per-step recording), if available ------
    batch_times = []
    batch_final_qpos = None
    try:
        from mujoco import batch as mj_batch
    except ImportError:
        mj_batch = None
    if mj_batch is not None and ctrl_seq is not None:
        log("batch skipped: it runs constant controls, --ctrl gives a sequence")
    elif mj_batch is not None:
        ispec = int(mujoco.mjtState.mjSTATE_INTEGRATION)  # includes warmstart
        restore()
        istate0 = np.empty(mujoco.mj_stateSize(m, ispec), dtype=np.float64)
        mujoco.mj_getState(m, d, istate0, ispec)
        b = mj_batch.Batch(m, nsim=1, nthread=1, persistent=True)
        b.state[0] = istate0
        b.step(nstep=min(n, 1000))  # untimed: allocation, caches
        for _ in range(args.repeats):
            b.state[0] = istate0
            t0 = time.perf_counter_ns()
            b.step(nstep=n)
            batch_times.append((time.perf_counter_ns() - t0) / 1e3 / n)
        batch_final_qpos = b.get_data(0).qpos.copy()
        log("batch   us/step:", ["%.3f" % x for x in batch_times])

    # ---- plain Python loop --------------------------------------------------
    step = mujoco.mj_step
    py_times = []
    nefc = []
    ncon = []
    if ctrl_seq is not None:
        restore()
    for r in range(args.repeats):
        if ctrl_seq is None:
            restore()
            t0 = time.perf_counter_ns()
            for _ in range(n):
                step(m, d)
        else:
            rows = ctrl_seq[args.warmup + r * n:args.warmup + (r + 1) * n]
            dctrl = d.ctrl
            t0 = time.perf_counter_ns()
            for row in rows:
                dctrl[:] = row
                step(m, d)
        py_times.append((time.perf_counter_ns() - t0) / 1e3 / n)
        nefc.append(int(d.nefc))
        ncon.append(int(d.ncon))
    py_final_qpos = d.qpos.copy()
    log("pyloop  us/step:", ["%.3f" % x for x in py_times])

    finite = bool(np.all(np.isfinite(py_final_qpos)) and np.all(np.isfinite(roll_final_qpos))
                  and np.all(np.isfinite(d.qvel)))
    # MuJoCo auto-resets to qpos0 on NaN/huge values (mjWARN_BAD*), which would
    # hide a blow-up from the isfinite check: count those warnings too.
    datas = [d] + ([b.get_data(0)] if batch_times else [])
    warn = {}
    for w in ("mjWARN_BADQPOS", "mjWARN_BADQVEL", "mjWARN_BADQACC", "mjWARN_INERTIA",
              "mjWARN_CNSTRFULL", "mjWARN_CONTACTFULL"):
        i = int(getattr(mujoco.mjtWarning, w))
        cnt = sum(int(dd.warning[i].number) for dd in datas)
        if cnt:
            warn[w] = cnt
    if any(k.startswith("mjWARN_BADQ") for k in warn):
        finite = False
    if warn:
        log("MuJoCo warnings:", warn)
    diff = float(np.max(np.abs(py_final_qpos - roll_final_qpos))) if m.nq else 0.0
    if batch_final_qpos is not None and m.nq:
        finite = finite and bool(np.all(np.isfinite(batch_final_qpos)))
        diff = max(diff, float(np.max(np.abs(py_final_qpos - batch_final_qpos))))
    if not math.isfinite(diff) or diff > 1e-9:
        log(f"WARNING: C-loop (rollout/batch) and python loop final qpos differ by {diff}")
    # constraint residual of the equality constraints at the end (0 if none)
    eq_resid = None
    if m.neq and d.nefc:
        is_eq = d.efc_type == int(mujoco.mjtConstraint.mjCNSTR_EQUALITY)
        if np.any(is_eq):
            eq_resid = float(np.max(np.abs(d.efc_pos[is_eq])))

    out = {
        "engine": "mujoco",
        "version": mujoco.__version__,
        "nq": int(m.nq),
        "nv": int(m.nv),
        "nbody": int(m.nbody),
        "neq": int(m.neq),
        "us_per_step_rollout_median": statistics.median(roll_times),
        "us_per_step_rollout_min": min(roll_times),
        "us_per_step_pyloop_median": statistics.median(py_times),
        "us_per_step_pyloop_min": min(py_times),
        "us_per_step_batch_median": statistics.median(batch_times) if batch_times else None,
        "us_per_step_batch_min": min(batch_times) if batch_times else None,
        "steps": n,
        "repeats": args.repeats,
        "warmup": args.warmup,
        "finite": finite,
        "warnings": warn,
        "integrator": enum_name(mujoco.mjtIntegrator, m.opt.integrator),
        "solver": enum_name(mujoco.mjtSolver, m.opt.solver),
        "timestep": float(m.opt.timestep),
        "nefc_end": nefc[-1],
        "ncon_end": ncon[-1],
        "ctrl_file": args.ctrl,
        "eq_residual_end": eq_resid,
        "c_loops_vs_pyloop_max_qpos_diff": diff,
        "contact_disabled": bool(m.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_CONTACT)),
    }
    print(json.dumps(json_safe(out), allow_nan=False), flush=True)
    return 0  # "finite" in the JSON reports blow-ups; non-zero exit only on errors


if __name__ == "__main__":
    sys.exit(main())
