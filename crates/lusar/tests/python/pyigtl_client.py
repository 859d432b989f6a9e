"""A real OpenIGTLink peer for lusar's tests: pyigtl's client connects to a server, gathers every TRANSFORM and
IMAGE it receives, grouped by time stamp, until it has FRAMES complete frames or TIMEOUT seconds pass, and prints
them as JSON on stdout (matrices row-major; an image as its shape, ijk-to-world matrix and pixel sum).

usage: python pyigtl_client.py HOST PORT FRAMES TIMEOUT
"""
import json
import sys
import time

import numpy as np
import pyigtl

POLL_SECONDS = 0.002  # pyigtl keeps only the latest message per device: poll well under the frame period


def main():
    host, port, frames, timeout = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])
    client = pyigtl.OpenIGTLinkClient(host=host, port=port)
    by_time = {}
    start = time.time()

    def complete():
        return [f for f in by_time.values() if {"ProbeToReference", "ImageToProbe", "Image"} <= f.keys()]

    while len(complete()) < frames and time.time() - start < timeout:
        for m in client.get_latest_messages():
            frame = by_time.setdefault(repr(m.timestamp), {"timestamp": m.timestamp})
            if m.message_type == "TRANSFORM":
                frame[m.device_name] = np.asarray(m.matrix, dtype=float).tolist()
            elif m.message_type == "IMAGE":
                frame[m.device_name] = {
                    "shape": list(m.image.shape),
                    "ijk_to_world": np.asarray(m.ijk_to_world_matrix, dtype=float).tolist(),
                    "pixel_sum": int(np.asarray(m.image, dtype=np.int64).sum()),
                    "dtype": str(m.image.dtype),
                }
        time.sleep(POLL_SECONDS)
    client.stop()
    out = sorted(complete(), key=lambda f: f["timestamp"])
    json.dump({"pyigtl": pyigtl.__version__ if hasattr(pyigtl, "__version__") else "?", "frames": out}, sys.stdout)


if __name__ == "__main__":
    main()
