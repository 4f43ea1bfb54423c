#!/usr/bin/env python3
"""scipy reference for the AI-BMI DSP chain (SPEC section 2, steps 1-4 and resampling).

  fixture --in FILE.edf --out FILE.npy   causal sosfilt of the filter chain designed with scipy at the
                                         file's rate, zero initial state; float64 channels x samples,
                                         physical units (the committed test fixture)
  bench --in DATA.npy --fs HZ            times the same chain plus resample_poly on the array; prints JSON
"""
import argparse
import json
import time

import numpy as np
import scipy
import scipy.signal as sig


def design(fs, line_hz=60.0):
    """The cascade of SPEC section 2: low-pass, high-pass, notches (skipped at or above Nyquist), band-pass."""
    sos = [sig.butter(4, 40.0, "lowpass", fs=fs, output="sos"), sig.butter(5, 4.0, "highpass", fs=fs, output="sos")]
    for harmonic, q in [(1, 10.0), (1, 4.0), (2, 5.0), (3, 2.0)]:
        f0 = line_hz * harmonic
        if f0 >= fs / 2:
            continue
        b, a = sig.iirnotch(f0, q, fs=fs)
        sos.append(np.concatenate([b, a])[None, :])
    sos.append(sig.butter(5, [4.0, 40.0], "bandpass", fs=fs, output="sos"))
    return np.concatenate(sos, axis=0)


def fixture(args):
    import pyedflib

    with pyedflib.EdfReader(args.input) as f:
        n = f.signals_in_file
        fs = f.getSampleFrequency(0)
        x = np.stack([f.readSignal(i) for i in range(n)]).astype(np.float64)
    y = sig.sosfilt(design(fs), x, axis=1)
    np.save(args.out, y)
    print(f"wrote {args.out}: {y.shape} at {fs} Hz")


def bench(args):
    x = np.load(args.input)
    sos = design(args.fs)
    t0 = time.perf_counter()
    y = sig.sosfilt(sos, x, axis=1)
    y = sig.resample_poly(y, 1, int(round(args.fs / 100.0)), axis=1)
    seconds = time.perf_counter() - t0
    print(json.dumps({"seconds": seconds, "scipy": scipy.__version__, "shape": list(y.shape)}))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    f = sub.add_parser("fixture")
    f.add_argument("--in", dest="input", required=True)
    f.add_argument("--out", required=True)
    b = sub.add_parser("bench")
    b.add_argument("--in", dest="input", required=True)
    b.add_argument("--fs", type=float, required=True)
    args = p.parse_args()
    {"fixture": fixture, "bench": bench}[args.cmd](args)


if __name__ == "__main__":
    main()
