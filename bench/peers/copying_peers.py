"""The hydraulic copying system (docs/copying-model.md §1, Appendix V) in Python peers.

The same physics as anacomp's `src/copying/direct.rs`: states z, ż, θ, θ̇, P1, P2
(lb, in, s); Filippov dry friction (slip forward/backward with ∓Fw, or stick:
ż = 0, z̈ = 0 while |Fn| ≤ Fw); flow direction by the sign of e_v = aθ; signed
roots for reverse flow; the template x(t) piecewise linear (TEMPCON's printed
table), integrated segment by segment.

    python copying_peers.py scipy  REF.csv   # solve_ivp RK45, DOP853, LSODA, stick/slip as events
    python copying_peers.py bdsim  REF.csv   # bdsim block diagram
    python copying_peers.py pathsim REF.csv  # PathSim block diagram with zero-crossing events
    python copying_peers.py check  REF.csv   # scipy DOP853 rtol 1e-12 against the reference
    python copying_peers.py table  ROWS.tsv ACCURACY  # the Markdown table of all rows

Each configuration prints one tab-separated line:
    peer, configuration, wall seconds (best of the repeats), rhs evaluations, max|z - z_ref| (in)
or `peer, configuration, FAILED: reason`. Every configuration is bounded by an
alarm (CONFIG_SECONDS), so nothing hangs.
"""

import contextlib
import math
import signal
import sys
import time
import traceback

import numpy as np

CONFIG_SECONDS = 120

# --- Appendix V and the sheet's fixed assumptions (src/copying/params.rs) -------------
A, a, b, B = 6.0, 1.0, 2.0, 2.5e5
Cd, Cl, Cm = 0.62, 0.01, 600.0
F1, F2, Fk, Fw = 8.0, 140.0, 10.0, 100.0
Im, Km, Ks, M, ms = 2.0, 4e5, 30.0, 0.35, 1.5e-3
Ps, Pe, V = 350.0, 35.0, 60.0
W, rho, C, Cs, eps, omega_f = math.pi * 0.4, 7.8e-5, 0.0, 0.0, 0.1, 2000.0
v = 2.0
Fkm = a * Fk / b
omega_n = math.sqrt(4.0 * B * A * A / (M * V))
# TEMPCON's printed table (Appendix IV), the input of the thesis's run
TT = [0.0, 0.8, 1.2, 1.6, 1.8, 2.0, 2.2, 3.2, 3.6, 4.0, 5.0]
XX = [0.0, 0.329, 0.440, 0.500, 0.510, 0.500, 0.469, 0.180, 0.140, 0.180, 0.361]
END = TT[-1]
# the direct model's per-state reference scales: atol_i = rtol * REF_i
REF = np.array([1.0, v, 1e-3 / a, 1e-3 / a * omega_n, Ps, Ps])
Y0 = np.array([0.0, 0.0, 0.0, 0.0, 0.5 * (Ps + Pe), 0.5 * (Ps + Pe)])
K2 = 2.0 / rho
STICK, FORWARD, BACKWARD = 0, 1, -1


def x_on(seg, t):
    t0, t1, x0, x1 = TT[seg], TT[seg + 1], XX[seg], XX[seg + 1]
    return x0 + (t - t0) * (x1 - x0) / (t1 - t0)


def x_at(t):
    seg = min(max(np.searchsorted(TT, t, side="right") - 1, 0), len(TT) - 2)
    return x_on(seg, t)


def ssqrt(p):
    return math.copysign(math.sqrt(abs(p)), p)


def net_force(t, y):
    fd = (F1 - F2 * y[1]) * (1.0 + eps * math.sin(omega_f * t))
    return A * (y[4] - y[5]) + Fk + fd - C * y[1] + Ks * a * y[2]


def rhs(t, y, friction, x):
    """ds/dt in friction mode `friction` with stylus input x (in)."""
    z, zd, th, thd, p1, p2 = y
    ev = a * th
    x0 = z + b * th
    fn = net_force(t, y)
    if friction == STICK:
        dz, zdd = 0.0, 0.0
    elif friction == FORWARD:
        dz, zdd = zd, (fn - Fw) / M
    else:
        dz, zdd = zd, (fn + Fw) / M
    ff = 0.43 * W * ev * ((Ps - Pe) - (p1 - p2))
    thdd = (
        b * Km * (x - x0) + b * Fkm - a * Fk - Cm * thd - Cs * a * a * thd
        - Ks * a * a * th - a * ff - ms * a * zdd
    ) / (Im + ms * a * a)
    if ev >= 0.0:
        r1, r2 = Ps - p1, p2 - Pe
    else:
        r1, r2 = p1 - Pe, Ps - p2
    g = Cd * W * ev
    q1 = g * ssqrt(K2 * r1)
    q2 = g * ssqrt(K2 * r2)
    leak = Cl * (p1 - p2)
    dp1 = B * (q1 - A * dz - leak) / (V / 2.0 + A * z)
    dp2 = -B * (q2 - A * dz - leak) / (V / 2.0 - A * z)
    return [dz, zdd, thd, thdd, dp1, dp2]


def friction_at_rest(t, y):
    f = net_force(t, y)
    return FORWARD if f > Fw else BACKWARD if f < -Fw else STICK


def read_reference(path):
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    return data[:, 0], data[:, 1]


def max_err(t_ref, z_ref, t, z):
    zi = np.interp(t_ref, t, z) if len(t) != len(t_ref) else np.asarray(z)
    return float(np.max(np.abs(zi - z_ref)))


# --- scipy: solve_ivp with stick/slip as terminal events --------------------------------


def scipy_run(method, rtol, t_ref, max_step=1e-3):
    from scipy.integrate import solve_ivp

    nfev = 0
    t, y = 0.0, Y0.copy()
    friction = friction_at_rest(0.0, y)
    zs = np.empty_like(t_ref)
    done = np.zeros(len(t_ref), dtype=bool)
    seg = 0
    while t < END and seg < len(TT) - 1:
        t_stop = TT[seg + 1]
        if t >= t_stop:
            seg += 1
            continue
        s = seg
        fr = friction

        def f(tt, yy):
            return rhs(tt, yy, fr, x_on(s, tt))

        if fr == STICK:
            def ev(tt, yy):
                return Fw - abs(net_force(tt, yy))
        else:
            def ev(tt, yy):
                return yy[1] * fr
        ev.terminal = True
        ev.direction = -1
        sol = solve_ivp(f, (t, t_stop), y, method=method, rtol=rtol, atol=rtol * REF,
                        events=ev, dense_output=True, max_step=max_step)
        nfev += sol.nfev
        if sol.status < 0:
            raise RuntimeError(sol.message)
        t_end = sol.t[-1]
        mask = (~done) & (t_ref >= t - 1e-12) & (t_ref <= t_end + 1e-12)
        if mask.any():  # a short restart may hold no sample
            zs[mask] = sol.sol(t_ref[mask])[0]
        done |= mask
        y = sol.y[:, -1].copy()
        if sol.status == 1:  # an event: stick or slip changes
            if fr == STICK:
                friction = FORWARD if net_force(t_end, y) > 0 else BACKWARD
            else:
                y[1] = 0.0
                friction = friction_at_rest(t_end, y)
        t = t_end
        if t >= t_stop:
            seg += 1
    if not done.all():
        raise RuntimeError("samples missing")
    return zs, nfev


# --- bdsim: a block diagram; no state events, so friction is Fw·sgn(ż) -------------------


def bdsim_run(method, rtol, t_ref):
    with contextlib.redirect_stdout(sys.stderr):
        import bdsim

    sim = bdsim.BDSim(animation=False, graphics=False, progress=False, hold=False)
    bd = sim.blockdiagram()
    clock = bd.TIME()
    calls = [0]

    def slide(y, t):
        # Coulomb friction as a signum: a block diagram without state events
        # cannot hold the stick (ż = 0 while |Fn| ≤ Fw)
        calls[0] += 1
        fr = FORWARD if y[1] > 0 else BACKWARD if y[1] < 0 else friction_at_rest(t, y)
        return np.array(rhs(t, y, fr, x_at(t)))

    plant = bd.FUNCTION(slide, nin=2, nout=1)
    integ = bd.INTEGRATOR(x0=Y0.copy())
    bd.connect(integ, plant[0])
    bd.connect(clock, plant[1])
    bd.connect(plant, integ)
    bd.compile(verbose=False)
    # bdsim reports on stdout: keep it off the table's lines
    with contextlib.redirect_stdout(sys.stderr):
        out = sim.run(bd, T=END, dt=1e-3, solver=method, max_step=1e-3,
                      solver_args={"rtol": rtol, "atol": rtol * REF})
    t = np.asarray(out.t)
    z = np.asarray(out.x)[:, 0]
    return np.interp(t_ref, t, z), calls[0]


# --- PathSim: an ODE block fed by the template, stick/slip as zero-crossing events ------


def pathsim_run(solver_name, rtol, t_ref):
    import pathsim.solvers as solvers
    from pathsim import Connection, Simulation
    from pathsim.blocks import ODE, Scope, Source
    from pathsim.events import ZeroCrossing

    state = {"friction": friction_at_rest(0.0, Y0), "calls": 0}

    def f(y, u, t):
        state["calls"] += 1
        return np.array(rhs(t, y, state["friction"], float(np.atleast_1d(u)[0])))

    src = Source(lambda t: x_at(t))
    ode = ODE(f, Y0.copy())
    # samples every 1 ms (a Schedule event: the steps land on the samples)
    sco = Scope(sampling_period=1e-3)

    def guard(t):
        y = ode.engine.state
        if state["friction"] == STICK:
            return Fw - abs(net_force(t, y))
        return y[1] * state["friction"]

    def act(t):
        y = np.array(ode.engine.state, dtype=float)
        if state["friction"] == STICK:
            state["friction"] = FORWARD if net_force(t, y) > 0 else BACKWARD
        else:
            y[1] = 0.0
            ode.engine.set(y)
            state["friction"] = friction_at_rest(t, y)

    evt = ZeroCrossing(func_evt=guard, func_act=act, tolerance=1e-10)
    Solver = getattr(solvers, solver_name)
    sim = Simulation(
        [src, ode, sco],
        [Connection(src, ode), Connection(ode[0], sco)],
        events=[evt],
        dt=1e-5,
        dt_max=1e-3,
        Solver=Solver,
        tolerance_lte_rel=rtol,
        tolerance_lte_abs=rtol * 1e-3,
        log=False,
    )
    sim.run(END)
    t, data = sco.read()
    z = np.asarray(data)[0]
    return np.interp(t_ref, np.asarray(t), z), state["calls"]


# --- driver -----------------------------------------------------------------------------


class Timeout(Exception):
    pass


def _alarm(signum, frame):
    raise Timeout()


def bench(peer, config, fn, t_ref, z_ref, repeats):
    signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(CONFIG_SECONDS)
    try:
        best = math.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            z, nfev = fn()
            best = min(best, time.perf_counter() - t0)
            if best > 10.0:
                break
        err = float(np.max(np.abs(z - z_ref)))
        print(f"{peer}\t{config}\t{best:.6e}\t{nfev}\t{err:.3e}", flush=True)
    except Timeout:
        print(f"{peer}\t{config}\tFAILED: over {CONFIG_SECONDS} s", flush=True)
    except Exception as e:  # record any failure honestly
        msg = f"{type(e).__name__}: {e}".replace("\n", " ")[:300]
        print(f"{peer}\t{config}\tFAILED: {msg}", flush=True)
        traceback.print_exc(file=sys.stderr)
    finally:
        signal.alarm(0)


def table(path, accuracy, sine_accuracy=0.02):
    """The Markdown table of the rows in `path`, and the fastest configuration
    of each peer whose max|z - z_ref| is within `accuracy`. anacomp's patch
    rows carry the sine generator's output SIN too (its largest difference
    from the rtol-1e-12 run and its amplitude at the end, fractions of its
    amplitude): such a row counts only if its SIN is within `sine_accuracy`
    as well (the cutting force's sine hardly shows in z); the fastest by z
    alone is printed beside it, labelled as losing the sine."""
    rows, failed = [], []
    for line in open(path, encoding="utf-8"):
        parts = line.rstrip("\n").split("\t")
        if len(parts) in (5, 7):
            sine = (float(parts[5]), float(parts[6])) if len(parts) == 7 else None
            rows.append((parts[0], parts[1], float(parts[2]), int(parts[3]), float(parts[4]), sine))
        elif len(parts) == 3:
            failed.append(parts)
    print("| peer | configuration | wall time | rhs evaluations | max\\|z − z_ref\\| (in) "
          "| SIN: largest difference, amplitude at the end |")
    print("|---|---|---|---|---|---|")
    for peer, cfg, wall, nfev, err, sine in rows:
        s = "—" if sine is None else f"{sine[0] * 100:.1f} %, {sine[1] * 100:.0f} %"
        print(f"| {peer} | {cfg} | {wall * 1e3:.1f} ms | {nfev} | {err:.1e} | {s} |")
    for peer, cfg, why in failed:
        print(f"| {peer} | {cfg} | {why} | | | |")
    print()

    def fastest(keep):
        best = {}
        for peer, cfg, wall, nfev, err, sine in rows:
            if keep(err, sine) and (peer not in best or wall < best[peer][1]):
                best[peer] = (cfg, wall, err, sine)
        return best

    def sine_text(sine):
        return "" if sine is None else f", SIN {sine[0] * 100:.1f} % off, {sine[1] * 100:.0f} % at the end"

    best = fastest(lambda err, sine: err <= accuracy and (sine is None or sine[0] <= sine_accuracy))
    by_z = fastest(lambda err, sine: err <= accuracy)
    print(f"Fastest configuration of each within max|z − z_ref| ≤ {accuracy:g} in "
          f"(anacomp's patch: and its sine SIN within {sine_accuracy * 100:g} % of its amplitude):")
    print()
    for peer, (cfg, wall, err, sine) in best.items():
        print(f"- {peer}: {cfg}: {wall * 1e3:.1f} ms ({err:.1e} in{sine_text(sine)})")
        zc, zw, ze, zs = by_z[peer]
        if zc != cfg:
            print(f"  (fastest by z alone, losing the sine: {zc}: {zw * 1e3:.1f} ms "
                  f"({ze:.1e} in{sine_text(zs)}))")
    others = [(w, p, c) for p, (c, w, _, _) in best.items() if p not in ("anacomp", "anacomp-direct")]
    if "anacomp" in best and others:
        w, p, c = min(others)
        print()
        print(f"anacomp (patch) against the fastest peer ({p}, {c}): "
              f"{w / best['anacomp'][1]:.1f}× faster")
        if by_z["anacomp"][0] != best["anacomp"][0]:
            print(f"(by z alone, losing the sine: {w / by_z['anacomp'][1]:.1f}×)")


def main():
    which = sys.argv[1]
    if which == "table":
        table(sys.argv[2], float(sys.argv[3]) if len(sys.argv) > 3 else 2e-5)
        return
    t_ref, z_ref = read_reference(sys.argv[2])
    if which == "scipy":
        # max_step 1 ms, as anacomp's runs (the patch's record interval)
        for method in ["RK45", "DOP853", "LSODA"]:
            for rtol in [1e-3, 1e-4, 1e-5, 1e-6, 1e-8]:
                bench("scipy", f"solve_ivp {method} rtol {rtol:g}",
                      lambda: scipy_run(method, rtol, t_ref), t_ref, z_ref, 3)
        # and without a step limit, the peers' best chance at loose tolerances
        # (3e-3 and 2e-3 as well: anacomp's loose rows are tuned between
        # 1e-2 and 1e-3, so the peers get steps between them too; LSODA
        # meets 2e-5 in at 2e-3 and misses it just at 2.2e-3 and 3e-3)
        for method in ["RK45", "DOP853", "LSODA"]:
            for rtol in [1e-2, 3e-3, 2e-3, 1e-3]:
                bench("scipy", f"solve_ivp {method} rtol {rtol:g}, no max_step",
                      lambda: scipy_run(method, rtol, t_ref, math.inf), t_ref, z_ref, 3)
    elif which == "check":
        bench("scipy", "solve_ivp DOP853 rtol 1e-12 (check of the reference)",
              lambda: scipy_run("DOP853", 1e-12, t_ref), t_ref, z_ref, 1)
    elif which == "bdsim":
        for method, rtol in [("RK45", 1e-4), ("RK45", 1e-5), ("RK45", 1e-6), ("LSODA", 1e-4)]:
            bench("bdsim", f"{method} rtol {rtol:g}, friction Fw·sgn(ż)",
                  lambda: bdsim_run(method, rtol, t_ref), t_ref, z_ref, 1)
    elif which == "pathsim":
        for solver in ["RKDP54", "RKBS32"]:
            for rtol in [1e-2, 1e-3, 1e-4, 1e-6]:
                bench("pathsim", f"{solver} rtol {rtol:g}, stick/slip ZeroCrossing",
                      lambda: pathsim_run(solver, rtol, t_ref), t_ref, z_ref, 1)
    else:
        sys.exit(f"unknown peer {which}")


if __name__ == "__main__":
    main()
