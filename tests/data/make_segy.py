#!/usr/bin/python3
"""Writes small SEG-Y fixtures with python3-segyio for tests/io/segy_test.cpp.

usage: make_segy.py OUT CASE
Survey (every case): inlines 10,12,14,16 (step 2) x crosslines 100..104, 50 samples,
4 ms interval, delay recording time 200 ms. Trace (il, xl) holds
    value(il, xl, k) = il * 100 + xl + 0.5 * k
CDP X/Y (scalar -100, i.e. stored in centimetres) of inline index a = (il-10)/2 and
crossline index b = xl-100:  x = 431000.25 + 30 a + 10 b,  y = 6478000.5 - 20 a + 40 b.
Cases:
  gap        IBM float, trace (il 12, xl 102) missing
  ieee       IEEE float, same gap
  lsb        IEEE float, little-endian file
  shuffled   IEEE float, complete, traces in a random (seeded) order
  custom     IEEE float, inline in byte 9, crossline in byte 21, bytes 189/193 zero
  duplicate  IEEE float, trace (il 14, xl 101) written twice
  badlen     IEEE float, trace 3's header says 40 samples
  int16 int8 int32   integer samples (value rounded: il + xl - 100 + k for int8/int16/int32)
"""
import random
import struct
import sys

import numpy as np
import segyio

ILINES = [10, 12, 14, 16]
XLINES = [100, 101, 102, 103, 104]
NS = 50


def value(il, xl, k):
    return il * 100 + xl + 0.5 * k


def int_value(il, xl, k):
    return il + xl - 100 + k  # fits int8 (max 16 + 4 + 49 = 69)


def cdp(il, xl):
    a, b = (il - 10) // 2, xl - 100
    return 431000.25 + 30 * a + 10 * b, 6478000.5 - 20 * a + 40 * b


def write(path, case):
    bins = [(il, xl) for il in ILINES for xl in XLINES]
    if case in ("gap", "ieee", "lsb", "int16", "int8", "int32"):
        bins.remove((12, 102))
    if case == "duplicate":
        bins.insert(7, (14, 101))
    if case == "shuffled":
        random.Random(7).shuffle(bins)
    fmt = 1 if case == "gap" else 5
    spec = segyio.spec()
    spec.format = fmt
    spec.samples = list(range(NS))
    spec.tracecount = len(bins)
    spec.endian = "little" if case == "lsb" else "big"
    integer = case in ("int16", "int8", "int32")
    with segyio.create(path, spec) as f:
        f.bin.update(hns=NS, hdt=4000, format=fmt)
        for t, (il, xl) in enumerate(bins):
            x, y = cdp(il, xl)
            h = {segyio.su.ns: NS, segyio.su.dt: 4000, segyio.su.delrt: 200,
                 segyio.su.scalco: -100, segyio.su.cdpx: round(x * 100), segyio.su.cdpy: round(y * 100)}
            if case == "custom":
                h.update({segyio.su.fldr: il, segyio.su.cdp: xl, segyio.su.iline: 0, segyio.su.xline: 0})
            else:
                h.update({segyio.su.iline: il, segyio.su.xline: xl})
            if case == "badlen" and t == 2:
                h[segyio.su.ns] = 40
            f.header[t] = h
            fn = int_value if integer else value
            f.trace[t] = np.array([fn(il, xl, k) for k in range(NS)], dtype=np.float32)
    if integer:
        repack(path, case, len(bins))


def repack(path, case, count):
    """segyio 1.8 only writes 4-byte floats: rewrite the samples as big-endian integers."""
    code, pack = {"int16": (3, ">h"), "int8": (8, ">b"), "int32": (2, ">i")}[case]
    with open(path, "rb") as f:
        data = f.read()
    head = bytearray(data[:3600])
    head[3224:3226] = struct.pack(">h", code)
    out = [bytes(head)]
    block = 240 + 4 * NS
    for t in range(count):
        tr = data[3600 + t * block: 3600 + (t + 1) * block]
        samples = struct.unpack(">%df" % NS, tr[240:])
        out.append(tr[:240] + b"".join(struct.pack(pack, int(round(s))) for s in samples))
    with open(path, "wb") as f:
        f.write(b"".join(out))


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    write(sys.argv[1], sys.argv[2])
