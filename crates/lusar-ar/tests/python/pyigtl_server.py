"""A real OpenIGTLink peer for lusar's tests: pyigtl's server on loopback PORT sends a known TRANSFORM and a known
IMAGE, again every 50 ms (pyigtl's server drops what it sends while no client is connected), for SECONDS seconds.
Prints "READY <port>" once listening (PORT 0 lets the system choose).

The values (both sides compute them): TRANSFORM "ProbeToReference" = rotation of 30 degrees about z, translation
(10.5, -20.25, 30.125); IMAGE "Image" of 7 columns x 5 rows, uint8 pixel (row r, column c) = 10 r + c, ijk-to-world
= diag(0.5, 0.25, 1) with origin (1, 2, 3).

usage: python pyigtl_server.py PORT SECONDS
"""
import math
import sys
import time

import numpy as np
import pyigtl

RESEND_SECONDS = 0.05


def main():
    port, seconds = int(sys.argv[1]), float(sys.argv[2])
    server = pyigtl.OpenIGTLinkServer(port=port, local_server=True)
    a = math.radians(30.0)
    matrix = np.array([
        [math.cos(a), -math.sin(a), 0.0, 10.5],
        [math.sin(a), math.cos(a), 0.0, -20.25],
        [0.0, 0.0, 1.0, 30.125],
        [0.0, 0.0, 0.0, 1.0],
    ])
    rows, cols = 5, 7
    pixels = np.array([[10 * r + c for c in range(cols)] for r in range(rows)], dtype=np.uint8)
    ijk_to_world = np.array([[0.5, 0, 0, 1.0], [0, 0.25, 0, 2.0], [0, 0, 1.0, 3.0], [0, 0, 0, 1.0]])
    print(f"READY {server.server_address[1]}", flush=True)
    end = time.time() + seconds
    while time.time() < end:
        if server.is_connected():
            server.send_message(pyigtl.TransformMessage(matrix, device_name="ProbeToReference"), wait=False)
            # axes (k, j, i): one slice of 5 rows of 7 columns
            server.send_message(
                pyigtl.ImageMessage(pixels[np.newaxis, :, :], ijk_to_world_matrix=ijk_to_world, device_name="Image"),
                wait=False,
            )
        time.sleep(RESEND_SECONDS)
    server.stop()


if __name__ == "__main__":
    main()
