#!/usr/bin/env python3
"""Builds the fuzz corpora in a build tree (scripts/fuzz.sh runs it).

corpus/<target>/ gets the committed seeds (tests/fuzz/seeds/<target>) plus:
  fuzz_track_reader      the first 60 lines of each recorded track in
                         SHARED/data/tracks (option byte 0, 1 or 2 in front)
  fuzz_estimator_stream  the first 64 samples of some recorded tracks,
                         encoded as the target's byte stream, once per estimator
  fuzz_pcd_detect        small ball clouds in PCD binary and binary_compressed
Existing corpus files (what earlier runs found) are kept. Shared files are
read at run time and never committed. The committed seeds of
fuzz_estimator_stream are synthetic throws (--write-stream-seeds), so the
target's ctest has seeds in a clone without ../shared.
"""
import argparse
import math
import os
import shutil
import struct
import sys


def copy_seeds(seed_root, out_root, target):
    src = os.path.join(seed_root, target)
    dst = os.path.join(out_root, target)
    os.makedirs(dst, exist_ok=True)
    if os.path.isdir(src):
        for name in sorted(os.listdir(src)):
            shutil.copyfile(os.path.join(src, name), os.path.join(dst, "seed_" + name))
    return dst


def read_track(path, max_rows):
    rows = []
    with open(path) as f:
        f.readline()
        for line in f:
            parts = line.strip().split(",")
            if len(parts) < 4:
                continue
            rows.append([float(p) for p in parts[:4]])
            if len(rows) >= max_rows:
                break
    return rows


def estimator_stream(index, rows):
    # Byte 0: estimator; bytes 1-6: the plausible flight (unused: positions are raw).
    out = bytearray([index, 128, 128, 128, 128, 128, 128])
    t_prev = 0.0
    for t, x, y, z in rows:
        op = (7 << 4) | 1  # time = last time + raw double, R = sigma^2 I
        out += bytes([op]) + struct.pack("<d", t - t_prev)
        out += bytes([0x07]) + struct.pack("<ddd", x, y, z)  # raw positions
        out += bytes([16])  # sigma 1 mm
        t_prev = t
    return bytes(out)


def synthetic_stream(index, frames, variant):
    """A plausible throw in the target's encoding: bytes 1-6 pick p0 = 0 and v0 = (3, 1, 4) m/s,
    then `frames` frames 5 ms apart with small noise, sigma 1 mm; variant 1 adds a reset, a
    repeated time, a NaN position and a non-SPD R halfway."""
    out = bytearray([index, 128, 128, 128, 128 + 30, 128 + 10, 128 + 40])
    for i in range(frames):
        if variant == 1 and i == frames // 2:
            out += bytes([(4 << 4) | 1, 0, 128, 128, 128, 16])       # same time again: stale
            out += bytes([(0 << 4) | 1, 4, 0x01]) + struct.pack("<d", float("nan")) + bytes([128, 128, 16])
            out += bytes([(0 << 4) | 9, 4, 0, 128, 128, 128]) + struct.pack("<ddd", 1e-6, -1.0, 1e-6)
            out += bytes([0])                                          # reset()
        out += bytes([(0 << 4) | 1, 4, 0, 128 + (i * 7) % 9 - 4, 128 + (i * 5) % 7 - 3, 128 + (i * 3) % 5 - 2, 16])
    return bytes(out)


def write_synthetic_stream_seeds(dst, estimators):
    os.makedirs(dst, exist_ok=True)
    for index in range(estimators):
        for variant in (0, 1):
            with open(os.path.join(dst, "throw_%02d_%d.bin" % (index, variant)), "wb") as f:
                f.write(synthetic_stream(index, 40, variant))


def ball_points():
    pts = []
    for i in range(-10, 11):
        for j in range(-10, 11):
            x, y = 0.002 * i, 0.002 * j
            h2 = 0.02 ** 2 - x * x - y * y
            if h2 > 0:
                pts.append((x, y, 0.6 - math.sqrt(h2), 255, 130, 20))
            else:
                pts.append((x, y, 0.9, 128, 128, 128))
    return pts


def pcd_header(fmt, width, height):
    return ("# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z rgb\n"
            "SIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH %d\nHEIGHT %d\n"
            "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS %d\nDATA %s\n" % (width, height, width * height, fmt)).encode()


def rgb_bits(r, g, b):
    return struct.pack("<I", (r << 16) | (g << 8) | b)


def lzf_literal(data):
    # LZF with literal runs only (control byte n-1 < 32, then n bytes): valid compressed data.
    out = bytearray()
    for i in range(0, len(data), 32):
        chunk = data[i:i + 32]
        out += bytes([len(chunk) - 1]) + chunk
    return bytes(out)


def pcd_files(dst):
    pts = ball_points()
    width, height = 21, 21  # organized, row-major
    binary = b"".join(struct.pack("<fff", x, y, z) + rgb_bits(r, g, b) for x, y, z, r, g, b in pts)
    with open(os.path.join(dst, "gen_binary.pcd"), "wb") as f:
        f.write(pcd_header("binary", width, height) + binary)
    # binary_compressed: fields one after the other (x..., y..., z..., rgb...), LZF.
    soa = b"".join(b"".join(struct.pack("<f", p[k]) for p in pts) for k in range(3))
    soa += b"".join(rgb_bits(r, g, b) for _, _, _, r, g, b in pts)
    packed = lzf_literal(soa)
    with open(os.path.join(dst, "gen_binary_compressed.pcd"), "wb") as f:
        f.write(pcd_header("binary_compressed", width, height) +
                struct.pack("<II", len(packed), len(soa)) + packed)


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", help="tests/fuzz/seeds")
    parser.add_argument("--shared", help="the shared/ folder beside the clone")
    parser.add_argument("--out", help="corpus root in the build tree")
    parser.add_argument("--estimators", type=int, default=10,
                        help="estimators in the library registry (estimator_names(): 10)")
    parser.add_argument("--write-stream-seeds", metavar="DIR",
                        help="only write the synthetic fuzz_estimator_stream seeds to DIR "
                             "(how tests/fuzz/seeds/fuzz_estimator_stream was made)")
    args = parser.parse_args()
    if args.write_stream_seeds:
        write_synthetic_stream_seeds(args.write_stream_seeds, args.estimators)
        return
    if not (args.seeds and args.shared and args.out):
        parser.error("--seeds, --shared and --out are required")

    for target in ["fuzz_track_reader", "fuzz_detection_config", "fuzz_pcd_detect",
                   "fuzz_cli_args", "fuzz_estimator_stream"]:
        copy_seeds(args.seeds, args.out, target)

    tracks_dir = os.path.join(args.shared, "data", "tracks", "pam-o80")
    tracks = sorted(n for n in os.listdir(tracks_dir) if n.endswith(".csv")) if os.path.isdir(tracks_dir) else []
    if not tracks:
        print("make_corpus: %s absent: track seeds only from tests/fuzz/seeds" % tracks_dir, file=sys.stderr)
    reader_dst = os.path.join(args.out, "fuzz_track_reader")
    stream_dst = os.path.join(args.out, "fuzz_estimator_stream")
    for n, name in enumerate(tracks):
        path = os.path.join(tracks_dir, name)
        with open(path, "rb") as f:
            head = b"".join(f.readline() for _ in range(60))
        with open(os.path.join(reader_dst, "track_" + name), "wb") as f:
            f.write(bytes([n % 3]) + head)
        if n < 4:
            rows = read_track(path, 64)
            for index in range(args.estimators):
                with open(os.path.join(stream_dst, "track_%d_%s.bin" % (index, name[:-4])), "wb") as f:
                    f.write(estimator_stream(index, rows))
    pcd_files(os.path.join(args.out, "fuzz_pcd_detect"))
    print("make_corpus: %d recorded tracks used; corpora in %s" % (len(tracks), args.out))


if __name__ == "__main__":
    main()
