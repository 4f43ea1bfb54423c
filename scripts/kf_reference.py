#!/usr/bin/env python3
"""NumPy reference for the velocity Kalman filter and CLDA of SPEC sections 4 and 5.

This is an independent reimplementation written straight from the equations (numpy only). It shares no
code with the Rust crates and reads none of their files; its purpose is to make test fixtures the Rust
implementation is compared against, and to let a person run the same offline decode on any arrays.

Conventions (where SPEC leaves things open):
  state s = [p_x, p_y, v+x, v-x, v+y, v-y, 1]; observation y has m entries (16 normally, any m works)
  A = I with A[0,2]=g dt, A[0,3]=-g dt, A[1,4]=g dt, A[1,5]=-g dt, A[i,i]=(0.825**5)**dt (i=2..5), g=0.5
  W = diag(0,0,w,w,w,w,0), w=1
  statistics: a sample (x, y, weight) adds weight x x^T to R, weight y x^T to S, weight y y^T to T,
              weight to N; forgetting (x lambda on R, S, T, N) once per adapting tick, before the samples;
              lambda = exp(ln 0.5 / (half_life / dt)), half_life = inf gives lambda = 1
  C = S pinv(R) (numpy default rcond), columns 0, 1 zeroed; Q = (T - C S^T) / N
  Riccati iteration: Pp = A P A^T + W; K = Pp C^T inv(C Pp C^T + Q); P = (I - K C) Pp; rows/cols 0,1 of P = 0
  decoding: M1 = A - K C A, M2 = K, computed when loaded and at each sync only
  offline run per tick t: s[0:2] = cursor; intention from cursor/target; s = M1 s + M2 y; L1 clip of
              s[2:6] to 1; output s; then sync if trial start (M1, M2 from current stats and gain,
              s[2:6] = 0, no statistics update) else, if adapting, decay + add intention samples + one
              Riccati iteration on the running P, K

Commands:
  fixture OUTDIR [--seed 7] [--ticks 400] [--m 16] [--half-life 2000]
      writes OUTDIR/params/ (seed filter), obs.npy, cur.npy, tgt.npy, start.npy, states_fixed.npy,
      states_adapt.npy, final_adapt/ (decoder state after the adapting run), intent_example.json
  run --params DIR --obs O.npy --cursor C.npy --target T.npy --trial-start S.npy --out STATES.npy
      [--adapt] [--half-life S] [--dt S] [--save-params DIR]
      the offline run on given arrays. A and W are taken from the params directory (they are part of the
      saved decoder state); they are built from --dt only if A.npy / W.npy are missing. --dt also sets
      lambda.
"""
import argparse
import json
import math
import os

import numpy as np

G = 0.5
DT = 0.05
W_VEL = 1.0
HALF_LIFE = 2000.0
ETA_DIST = 0.2
TAN_22_5 = math.tan(math.radians(22.5))
PARAM_NAMES = ["R", "S", "T", "N", "A", "W", "P", "K"]


# ----------------------------------------------------------------------------- model matrices

def make_A(dt=DT, g=G):
    A = np.eye(7)
    A[0, 2] = g * dt
    A[0, 3] = -g * dt
    A[1, 4] = g * dt
    A[1, 5] = -g * dt
    a = (0.825 ** 5) ** dt
    for i in range(2, 6):
        A[i, i] = a
    return A


def make_W(w=W_VEL):
    W = np.zeros((7, 7))
    for i in range(2, 6):
        W[i, i] = w
    return W


def forgetting_factor(half_life, dt):
    if math.isinf(half_life):
        return 1.0
    return math.exp(math.log(0.5) / (half_life / dt))


# ----------------------------------------------------------------------------- sufficient statistics

class Stats:
    """R (7x7), S (m x 7), T (m x m), N (scalar)."""

    def __init__(self, m):
        self.R = np.zeros((7, 7))
        self.S = np.zeros((m, 7))
        self.T = np.zeros((m, m))
        self.N = 0.0

    def decay(self, lam):
        self.R = lam * self.R
        self.S = lam * self.S
        self.T = lam * self.T
        self.N = lam * self.N

    def add(self, x, y, weight):
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        self.R = self.R + weight * np.outer(x, x)
        self.S = self.S + weight * np.outer(y, x)
        self.T = self.T + weight * np.outer(y, y)
        self.N = self.N + weight

    def c_and_q(self):
        C = self.S @ np.linalg.pinv(self.R)
        C[:, 0] = 0.0
        C[:, 1] = 0.0
        Q = (self.T - C @ self.S.T) / self.N
        return C, Q


def riccati_iteration(A, W, C, Q, P):
    """One iteration; returns the new (P, K)."""
    Pp = A @ P @ A.T + W
    K = Pp @ C.T @ np.linalg.inv(C @ Pp @ C.T + Q)
    P = (np.eye(7) - K @ C) @ Pp
    P[0:2, :] = 0.0
    P[:, 0:2] = 0.0
    return P, K


# ----------------------------------------------------------------------------- intention

def intention(cursor, target):
    """List of (x, weight) samples for the intended state (split mode, authors' 22.5 deg snap)."""
    d = np.asarray(target, dtype=np.float64) - np.asarray(cursor, dtype=np.float64)
    l1 = abs(d[0]) + abs(d[1])
    if l1 == 0.0:
        return [(np.array([0, 0, 0, 0, 0, 0, 1.0]), 1.0)]
    eta = min(l1 / ETA_DIST, 1.0)
    u = d / l1
    ix = 2 if u[0] >= 0 else 3
    iy = 4 if u[1] >= 0 else 5
    if abs(d[1]) <= TAN_22_5 * abs(d[0]):
        x = np.array([0, 0, 0, 0, 0, 0, 1.0])
        x[ix] = eta
        return [(x, 1.0)]
    if abs(d[0]) <= TAN_22_5 * abs(d[1]):
        x = np.array([0, 0, 0, 0, 0, 0, 1.0])
        x[iy] = eta
        return [(x, 1.0)]
    x1 = np.array([0, 0, 0, 0, 0, 0, 1.0])
    x1[ix] = 1.0
    x2 = np.array([0, 0, 0, 0, 0, 0, 1.0])
    x2[iy] = 1.0
    return [(x1, eta * abs(u[0])), (x2, eta * abs(u[1]))]


# ----------------------------------------------------------------------------- seed and offline run

def one_hot_state(direction_index):
    """direction_index 0..3 = right, left, up, down -> state [0,0,r,l,u,d,1]."""
    x = np.array([0, 0, 0, 0, 0, 0, 1.0])
    x[2 + direction_index] = 1.0
    return x


def seed_filter(xs, ys, dt=DT, tol=1e-13, max_iter=2000):
    """Seed KF from training pairs (x_i, y_i), weight 1, no forgetting. Returns a params dict."""
    m = ys.shape[1]
    stats = Stats(m)
    for x, y in zip(xs, ys):
        stats.add(x, y, 1.0)
    A = make_A(dt)
    W = make_W()
    C, Q = stats.c_and_q()
    P = np.zeros((7, 7))
    K = np.zeros((7, m))
    for _ in range(max_iter):
        P, K_new = riccati_iteration(A, W, C, Q, P)
        delta = np.max(np.abs(K_new - K))
        K = K_new
        if delta < tol:
            break
    return {"R": stats.R, "S": stats.S, "T": stats.T, "N": np.array(stats.N),
            "A": A, "W": W, "P": P, "K": K}


def offline_run(params, obs, cur, tgt, start, adapt, half_life=HALF_LIFE, dt=DT):
    """Returns (states T x 7, final params dict)."""
    obs = np.asarray(obs, dtype=np.float64)
    m = obs.shape[1]
    stats = Stats(m)
    stats.R = np.array(params["R"], dtype=np.float64)
    stats.S = np.array(params["S"], dtype=np.float64)
    stats.T = np.array(params["T"], dtype=np.float64)
    stats.N = float(params["N"])
    A = np.array(params["A"], dtype=np.float64)
    W = np.array(params["W"], dtype=np.float64)
    P = np.array(params["P"], dtype=np.float64)
    K = np.array(params["K"], dtype=np.float64)
    lam = forgetting_factor(half_life, dt)

    C, _ = stats.c_and_q()
    M1 = A - K @ C @ A
    M2 = K.copy()

    s = np.array([0, 0, 0, 0, 0, 0, 1.0])
    states = np.zeros((obs.shape[0], 7))
    for t in range(obs.shape[0]):
        s[0:2] = cur[t]
        samples = intention(cur[t], tgt[t])
        s = M1 @ s + M2 @ obs[t]
        speed = np.sum(np.abs(s[2:6]))
        if speed > 1.0:
            s[2:6] = s[2:6] / speed
        states[t] = s
        if start[t]:
            C, _ = stats.c_and_q()
            M1 = A - K @ C @ A
            M2 = K.copy()
            s[2:6] = 0.0
        elif adapt:
            stats.decay(lam)
            for x, weight in samples:
                stats.add(x, obs[t], weight)
            C, Q = stats.c_and_q()
            P, K = riccati_iteration(A, W, C, Q, P)
    final = {"R": stats.R, "S": stats.S, "T": stats.T, "N": np.array(stats.N),
             "A": A, "W": W, "P": P, "K": K}
    return states, final


# ----------------------------------------------------------------------------- files

def save_params(directory, params):
    os.makedirs(directory, exist_ok=True)
    for name in PARAM_NAMES:
        np.save(os.path.join(directory, name + ".npy"), np.asarray(params[name], dtype=np.float64))


def load_params(directory, dt=DT):
    params = {}
    for name in PARAM_NAMES:
        path = os.path.join(directory, name + ".npy")
        if os.path.exists(path):
            params[name] = np.load(path).astype(np.float64)
        elif name == "A":
            params[name] = make_A(dt)
        elif name == "W":
            params[name] = make_W()
        else:
            raise SystemExit(f"missing {path}")
    return params


# ----------------------------------------------------------------------------- synthetic data

def state_from_direction(u):
    """Velocity part = rectified unit-L1 vector of the 2-D direction u; positions 0; constant 1."""
    l1 = abs(u[0]) + abs(u[1])
    u = u / l1
    return np.array([0, 0, max(u[0], 0), max(-u[0], 0), max(u[1], 0), max(-u[1], 0), 1.0])


def make_fixture(args):
    rng = np.random.default_rng(args.seed)
    m = args.m
    noise = 0.5
    C_gen = rng.normal(size=(m, 7))

    # seed filter from 600 prompted one-hot training pairs
    directions = rng.integers(0, 4, size=600)
    xs = np.stack([one_hot_state(k) for k in directions])
    ys = xs @ C_gen.T + noise * rng.normal(size=(600, m))
    params = seed_filter(xs, ys)

    # observations from a slowly wandering intended direction
    n = args.ticks
    theta = rng.uniform(0, 2 * math.pi)
    obs = np.zeros((n, m))
    for t in range(n):
        theta += rng.normal(0.0, 0.1)
        x = state_from_direction(np.array([math.cos(theta), math.sin(theta)]))
        obs[t] = C_gen @ x + noise * rng.normal(size=m)

    # 60-tick trials, targets at radius 0.7 on 8 angles, cursor moving toward the target with noise
    trial = 60
    cur = np.zeros((n, 2))
    tgt = np.zeros((n, 2))
    start = np.zeros(n)
    order = []
    c = np.zeros(2)
    target = np.zeros(2)
    for t in range(n):
        if t % trial == 0:
            if not order:
                order = list(rng.permutation(8))
            angle = order.pop(0) * math.pi / 4
            target = 0.7 * np.array([math.cos(angle), math.sin(angle)])
            c = np.zeros(2)
            start[t] = 1.0
        else:
            d = target - c
            dist = np.linalg.norm(d)
            step = 0.015 * d / dist if dist > 0.015 else d
            c = np.clip(c + step + rng.normal(0.0, 0.01, size=2), -1.0, 1.0)
        cur[t] = c
        tgt[t] = target

    out = args.outdir
    os.makedirs(out, exist_ok=True)
    save_params(os.path.join(out, "params"), params)
    np.save(os.path.join(out, "obs.npy"), obs)
    np.save(os.path.join(out, "cur.npy"), cur)
    np.save(os.path.join(out, "tgt.npy"), tgt)
    np.save(os.path.join(out, "start.npy"), start)

    states_fixed, _ = offline_run(params, obs, cur, tgt, start, adapt=False, half_life=args.half_life)
    states_adapt, final = offline_run(params, obs, cur, tgt, start, adapt=True, half_life=args.half_life)
    np.save(os.path.join(out, "states_fixed.npy"), states_fixed)
    np.save(os.path.join(out, "states_adapt.npy"), states_adapt)
    save_params(os.path.join(out, "final_adapt"), final)

    example = {"cursor": [0.0, 0.0], "target": [0.15, 0.35],
               "samples": [{"x": x.tolist(), "weight": w} for x, w in intention((0.0, 0.0), (0.15, 0.35))]}
    with open(os.path.join(out, "intent_example.json"), "w") as f:
        json.dump(example, f, indent=2)

    print(f"wrote fixture to {out}: m={m}, ticks={n}, half_life={args.half_life}")
    print(f"max |states_adapt - states_fixed| = {np.max(np.abs(states_adapt - states_fixed)):.6g}")


def run_cmd(args):
    params = load_params(args.params, args.dt)
    obs = np.load(args.obs).astype(np.float64)
    cur = np.load(args.cursor).astype(np.float64)
    tgt = np.load(args.target).astype(np.float64)
    start = np.load(args.trial_start).astype(np.float64)
    states, final = offline_run(params, obs, cur, tgt, start, adapt=args.adapt,
                                half_life=args.half_life, dt=args.dt)
    np.save(args.out, states)
    print(f"wrote {args.out}: {states.shape}")
    if args.save_params:
        save_params(args.save_params, final)
        print(f"wrote decoder state to {args.save_params}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)

    fx = sub.add_parser("fixture", help="write synthetic inputs and reference outputs")
    fx.add_argument("outdir")
    fx.add_argument("--seed", type=int, default=7)
    fx.add_argument("--ticks", type=int, default=400)
    fx.add_argument("--m", type=int, default=16)
    fx.add_argument("--half-life", type=float, default=HALF_LIFE, help="seconds, or inf")

    rn = sub.add_parser("run", help="offline run on given arrays")
    rn.add_argument("--params", required=True)
    rn.add_argument("--obs", required=True)
    rn.add_argument("--cursor", required=True)
    rn.add_argument("--target", required=True)
    rn.add_argument("--trial-start", required=True)
    rn.add_argument("--out", required=True)
    rn.add_argument("--adapt", action="store_true")
    rn.add_argument("--half-life", type=float, default=HALF_LIFE, help="seconds, or inf")
    rn.add_argument("--dt", type=float, default=DT)
    rn.add_argument("--save-params")

    args = ap.parse_args()
    if args.cmd == "fixture":
        make_fixture(args)
    else:
        run_cmd(args)


if __name__ == "__main__":
    main()
