#!/usr/bin/env python3
"""Generates the Farnebäck reference data in tests/data/farneback/ (see its README.md).

    python3 scripts/make-flow-reference.py [OUT_DIR]

Use scripts/make-flow-reference.sh, which runs this in a temporary virtualenv with the pinned
versions below. Everything is deterministic: a seeded numpy generator makes a textured base
image, the three scenes are warped from it in float64, and OpenCV computes its flow on each
pair. The base is a float64 image slightly larger than the frames (a margin of MARGIN px), so
that the warped frame samples real texture near its borders instead of an extrapolation.

Scenes (frames of W x H, 8-bit gray):
  trans  the second frame is the first shifted by (1.7, -0.8) px (right and up)
  rot    the second frame is the first rotated by 0.5 deg about ((W-1)/2, (H-1)/2),
         counter-clockwise as seen on the screen (x right, y down)
  same   both frames identical

The ground truth uses OpenCV's convention prev(y, x) ~ next(y + flow_y, x + flow_x): the
flow at p is M(p) - p, where M maps a point of the first frame to its place in the second.
The second frame is next(q) = I(M^-1(q)), with I the bilinear interpolant of the float base;
so next(M(p)) = I(p) = prev(p) holds exactly before the frames are rounded to 8 bits.
"""

import os
import sys

import numpy as np
import cv2

OPENCV_VERSION = "5.1.0"  # opencv-python-headless==5.1.0.95
NUMPY_VERSION = "2.4.6"
SEED = 20261216
W, H = 320, 240
MARGIN = 16
# Octaves of the texture: (Gaussian sigma of the blur in px, relative amplitude). The mix is
# chosen to resemble a smooth, band-limited camera texture with a dominant scale of a few px.
OCTAVES = [(1.0, 0.4), (2.0, 0.7), (3.5, 1.0), (7.0, 0.4), (14.0, 0.2)]
MEAN, STD = 128.0, 32.0
SHIFT = (1.7, -0.8)  # (x, y) px, the `trans` flow
ANGLE_DEG = 0.5  # the `rot` rotation, counter-clockwise on screen
# cv2.calcOpticalFlowFarneback(prev, next, None, pyr_scale, levels, winsize, iterations,
# poly_n, poly_sigma, flags)
FARNEBACK = dict(pyr_scale=0.5, levels=3, winsize=15, iterations=3, poly_n=5, poly_sigma=1.2)


def base_image(rng):
    """The float64 texture on a (H + 2 MARGIN) x (W + 2 MARGIN) canvas: white noise filtered
    by a sum of Gaussians in the Fourier domain (periodic on a larger square, then cropped),
    scaled to MEAN and STD."""
    n = 512
    freq_y = np.fft.fftfreq(n)[:, None]
    freq_x = np.fft.fftfreq(n)[None, :]
    f2 = (2.0 * np.pi) ** 2 * (freq_x**2 + freq_y**2)
    total = np.zeros((n, n))
    for sigma, amplitude in OCTAVES:
        noise = rng.standard_normal((n, n))
        blurred = np.real(np.fft.ifft2(np.fft.fft2(noise) * np.exp(-0.5 * sigma**2 * f2)))
        total += amplitude * blurred / blurred.std()
    h, w = H + 2 * MARGIN, W + 2 * MARGIN
    crop = total[:h, :w]
    return MEAN + STD * (crop - crop.mean()) / crop.std()


def bilinear(img, x, y):
    """The bilinear interpolant of img (float64) at canvas coordinates x, y (float64 arrays
    of one shape), exact in float64; every sample must lie inside the canvas."""
    x0, y0 = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
    assert x0.min() >= 0 and y0.min() >= 0
    assert x0.max() + 1 < img.shape[1] and y0.max() + 1 < img.shape[0]
    ax, ay = x - x0, y - y0
    return (1.0 - ay) * ((1.0 - ax) * img[y0, x0] + ax * img[y0, x0 + 1]) + ay * (
        (1.0 - ax) * img[y0 + 1, x0] + ax * img[y0 + 1, x0 + 1]
    )


def to_u8(img):
    return np.clip(np.floor(img + 0.5), 0, 255).astype(np.uint8)


def scenes(base):
    """(name, first frame, second frame, ground-truth flow (H, W, 2) float64) per scene."""
    y, x = np.mgrid[0:H, 0:W].astype(np.float64)
    prev = to_u8(base[MARGIN : MARGIN + H, MARGIN : MARGIN + W])
    out = []
    # trans: M(p) = p + SHIFT, M^-1(q) = q - SHIFT.
    dx, dy = SHIFT
    nxt = to_u8(bilinear(base, x - dx + MARGIN, y - dy + MARGIN))
    gt = np.stack([np.full((H, W), dx), np.full((H, W), dy)], axis=-1)
    out.append(("trans", prev, nxt, gt))
    # rot: M(p) = c + R(-a)(p - c) with R(t) = [[cos t, -sin t], [sin t, cos t]] in (x, y)
    # pixel coordinates (y down), i.e. counter-clockwise on screen; M^-1(q) = c + R(a)(q - c).
    a = np.deg2rad(ANGLE_DEG)
    c, s = np.cos(a), np.sin(a)
    cx, cy = (W - 1) / 2.0, (H - 1) / 2.0
    px, py = x - cx, y - cy
    src_x = cx + c * px - s * py
    src_y = cy + s * px + c * py
    nxt = to_u8(bilinear(base, src_x + MARGIN, src_y + MARGIN))
    to_x = cx + c * px + s * py
    to_y = cy - s * px + c * py
    gt = np.stack([to_x - x, to_y - y], axis=-1)
    out.append(("rot", prev, nxt, gt))
    # same: identical frames, zero flow.
    out.append(("same", prev, prev.copy(), np.zeros((H, W, 2))))
    return out


def write_flo(path, flow):
    """Middlebury .flo: float32 202021.25, int32 width, int32 height, then (u, v) float32
    per pixel, row-major, little-endian."""
    h, w, _ = flow.shape
    with open(path, "wb") as f:
        f.write(np.array([202021.25], "<f4").tobytes())
        f.write(np.array([w, h], "<i4").tobytes())
        f.write(np.ascontiguousarray(flow, dtype="<f4").tobytes())


def central_epe(flow, gt):
    """Mean endpoint error over the centred W/2 x H/2 window."""
    win = (slice(H // 4, H // 4 + H // 2), slice(W // 4, W // 4 + W // 2))
    return float(np.hypot(*(flow[win] - gt[win]).transpose(2, 0, 1)).mean())


def main():
    out_dir = sys.argv[1] if len(sys.argv) > 1 else os.path.join(
        os.path.dirname(os.path.abspath(__file__)), "..", "tests", "data", "farneback"
    )
    if cv2.__version__ != OPENCV_VERSION or np.__version__ != NUMPY_VERSION:
        sys.exit(
            f"make-flow-reference: need OpenCV {OPENCV_VERSION} and numpy {NUMPY_VERSION}, "
            f"found OpenCV {cv2.__version__} and numpy {np.__version__} "
            "(run scripts/make-flow-reference.sh)"
        )
    print(f"make-flow-reference: OpenCV {cv2.__version__}, numpy {np.__version__}, seed {SEED}")
    # One thread: OpenCV's parallel stages then run in one fixed order.
    cv2.setNumThreads(1)
    os.makedirs(out_dir, exist_ok=True)
    base = base_image(np.random.default_rng(SEED))
    png = [cv2.IMWRITE_PNG_COMPRESSION, 9]
    for name, prev, nxt, gt in scenes(base):
        stem = os.path.join(out_dir, f"{name}_{W}x{H}")
        for i, img in enumerate((prev, nxt)):
            if not cv2.imwrite(f"{stem}_f{i}.png", img, png):
                sys.exit(f"make-flow-reference: could not write {stem}_f{i}.png")
        write_flo(f"{stem}_gt.flo", gt)
        for tag, flags in [("box", 0), ("gauss", cv2.OPTFLOW_FARNEBACK_GAUSSIAN)]:
            flow = cv2.calcOpticalFlowFarneback(prev, nxt, None, flags=flags, **FARNEBACK)
            write_flo(f"{stem}_opencv_{tag}.flo", flow)
            print(
                f"  {name:<5} {tag:<5} mean flow ({flow[..., 0].mean():+.4f}, "
                f"{flow[..., 1].mean():+.4f}) px, central mean endpoint error against the "
                f"ground truth {central_epe(flow.astype(np.float64), gt):.4f} px"
            )
    print(f"make-flow-reference: wrote {os.path.normpath(out_dir)}")


if __name__ == "__main__":
    main()
