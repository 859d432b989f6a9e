"""lusar-vision vs OpenCV 4.10, side by side in one run (see run.sh, which sets up the venv and the Rust binary).

Speed: median time per image over REPEATS runs, one thread each (cv2.setNumThreads(1)), on the 26 real 640x480 images:
  ours = detect_board (9x6), OpenCV = findChessboardCorners + cornerSubPix(5x5, EPS+COUNT 30/0.1) and
  findChessboardCornersSB (default flags). Also the "not found" path at 720x486 (blank, noise).
Accuracy: on the rendered boards under target/vision-gt (exact area sampling, blur, noise, known truth), the RMS
  error of each method against truth. OpenCV's corners are matched to the truth by nearest neighbour (their order
  is not needed for an error figure); ours by id (a wrong id would count as an error of pixels).
"""
import argparse, glob, json, os, statistics, subprocess, time

import cv2
import numpy as np

cv2.setNumThreads(1)
ap = argparse.ArgumentParser()
ap.add_argument("--bin", required=True)
ap.add_argument("--repeats", type=int, default=30)
ap.add_argument("--rounds", type=int, default=3, help="passes over the images, ours and OpenCV interleaved per image")
ap.add_argument("--baseline-bin", help="an earlier build of vision_bench, timed alongside (before/after in one run)")
ap.add_argument("--speed-only", action="store_true", help="skip the accuracy comparison")
ap.add_argument("--data", default=os.environ.get("LUSAR_DATA", os.path.join(os.path.dirname(__file__), "../../../shared/data")))
args = ap.parse_args()
root = os.path.abspath(os.path.join(os.path.dirname(__file__), "../.."))
stereo = os.path.join(args.data, "opencv-stereo")
images = sorted(glob.glob(os.path.join(stereo, "*.jpg")))
crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 30, 0.1)


def med_time(fn, repeats):
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append((time.perf_counter() - t) * 1e3)
    return statistics.median(ts)


def classic(g, size=(9, 6)):
    ok, c = cv2.findChessboardCorners(g, size)
    if ok:
        c = cv2.cornerSubPix(g, c, (5, 5), (-1, -1), crit)
    return ok, c


def sb(g, size=(9, 6)):
    return cv2.findChessboardCornersSB(g, size)


def ours_times(paths, repeats, binary=None):
    out = subprocess.run([binary or args.bin, "time", str(repeats), "9", "6", *paths], check=True, capture_output=True, text=True).stdout
    return [json.loads(l) for l in out.splitlines() if l.strip()]


print("load average (1, 5, 15 min): %.2f %.2f %.2f" % os.getloadavg())
if images:
    print(f"== speed on {len(images)} real 640x480 images (median of {args.repeats} runs each, one thread)")
    # Ours and OpenCV alternate image by image, in several rounds, so that the shared machine's load hits both
    # alike; each figure is the median over the rounds of per-round medians.
    per = {p: ([], [], [], []) for p in images}
    corners = {}
    for _ in range(args.rounds):
        for p in images:
            g = cv2.imread(p, cv2.IMREAD_GRAYSCALE)
            o = ours_times([p], args.repeats)[0]
            corners[p] = o["corners"]
            per[p][0].append(o["median_ms"])
            per[p][1].append(med_time(lambda: classic(g), args.repeats))
            per[p][2].append(med_time(lambda: sb(g), max(3, args.repeats // 6)))
            if args.baseline_bin:
                per[p][3].append(ours_times([p], args.repeats, args.baseline_bin)[0]["median_ms"])
    rows = [(os.path.basename(p), statistics.median(per[p][0]), corners[p], statistics.median(per[p][1]),
             statistics.median(per[p][2])) for p in images]
    for name, o, n, c, s in rows:
        print(f"{name:12s} ours {o:7.3f} ms ({n} corners)  classic+subpix {c:7.3f} ms  SB {s:8.3f} ms  ratios {c / o:5.1f}x {s / o:6.1f}x")
    mo, mc, ms = (statistics.median(r[i] for r in rows) for i in (1, 3, 4))
    print(f"MEDIAN per image: ours {mo:.3f} ms, findChessboardCorners+cornerSubPix {mc:.3f} ms ({mc / mo:.1f}x), "
          f"findChessboardCornersSB {ms:.3f} ms ({ms / mo:.1f}x)")
    print(f"MEDIAN of per-image ratios: classic {statistics.median(r[3] / r[1] for r in rows):.1f}x, "
          f"SB {statistics.median(r[4] / r[1] for r in rows):.1f}x")
    if args.baseline_bin:
        mb = statistics.median(statistics.median(per[p][3]) for p in images)
        print(f"baseline build {args.baseline_bin}: {mb:.3f} ms per image ({mb / mo:.2f}x ours' time), "
              f"against classic {mc / mb:.1f}x")
else:
    print(f"SKIP: no real images under {stereo} (set LUSAR_DATA)")

print("== not found, 720x486")
tmp = os.path.join(root, "target", "vision-notfound")
os.makedirs(tmp, exist_ok=True)
rng = np.random.default_rng(7)
blank = np.full((486, 720), 128, np.uint8)
noise = rng.integers(0, 256, (486, 720), dtype=np.uint8)
for name, g in (("blank", blank), ("noise", noise)):
    path = os.path.join(tmp, f"{name}.png")
    cv2.imwrite(path, g)
    o = ours_times([path], args.repeats)[0]
    c = med_time(lambda: classic(g), 3)
    print(f"{name:6s} ours {o['median_ms']:.3f} ms ({o['corners']} corners)  findChessboardCorners {c:.3f} ms")

print("load average (1, 5, 15 min): %.2f %.2f %.2f" % os.getloadavg())
if args.speed_only:
    raise SystemExit(0)
gt = os.path.join(root, "target", "vision-gt")
print(f"== accuracy on rendered boards ({gt}): RMS vs truth (px), corners found")
out = subprocess.run([args.bin, "gt", gt], check=True, capture_output=True, text=True).stdout
ours = {r["name"]: r for r in map(json.loads, filter(str.strip, out.splitlines()))}


def rms_vs_truth(c, truth):
    if c is None:
        return float("nan"), 0
    c = c.reshape(-1, 2)
    t = truth[~np.isnan(truth[:, 0])]
    d = np.sqrt(((c[:, None, :] - t[None, :, :]) ** 2).sum(-1)).min(1)
    return float(np.sqrt((d ** 2).mean())), len(c)


wins = total = 0
agg = {"ours": [], "sb": [], "classic": []}
for png in sorted(glob.glob(os.path.join(gt, "*.png"))):
    name = os.path.basename(png)[:-4]
    with open(png[:-4] + ".txt") as f:
        head = f.readline().split()
    cols, rows_ = int(head[2]), int(head[4])
    truth = np.loadtxt(png[:-4] + ".txt", comments="#").reshape(-1, 2)
    g = cv2.imread(png, cv2.IMREAD_GRAYSCALE)
    ok_sb, c_sb = cv2.findChessboardCornersSB(g, (cols, rows_))
    ok_cl, c_cl = classic(g, (cols, rows_))
    e_sb, n_sb = rms_vs_truth(c_sb if ok_sb else None, truth)
    e_cl, n_cl = rms_vs_truth(c_cl if ok_cl else None, truth)
    o = ours[name]
    print(f"{name:18s} ours {o['rms_px']:.4f} ({o['corners']}/{o['of']}, wrong ids {o['wrong']})  SB {e_sb:.4f} ({n_sb})  classic+subpix {e_cl:.4f} ({n_cl})")
    if ok_sb and o["corners"] > 0:
        total += 1
        wins += o["rms_px"] <= e_sb
    for k, e in (("ours", o["rms_px"]), ("sb", e_sb), ("classic", e_cl)):
        if e == e:
            agg[k].append(e)
print(f"ours at or below SB on {wins} of {total} images both detected; median RMS ours {statistics.median(agg['ours']):.4f}, "
      f"SB {statistics.median(agg['sb']):.4f}, classic {statistics.median(agg['classic']):.4f} px")
