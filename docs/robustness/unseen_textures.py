"""Desk-like table textures made unlike the training's (lwr_control/world/textures.py), to test on.

    python docs/robustness/unseen_textures.py OUT_DIR     # writes OUT_DIR/<name>.jpg, seeded

Each is drawn by a generator the training scenes never use: marble veins from a turbulent sine,
cork granules, walnut with knots (rings around a few centres), MDF fibre board, mottled linoleum;
and three plain desk tops in colours outside the training's ranges (dark, white, blue-grey).
`lwr eval --table-texture OUT_DIR/walnut.jpg ...` puts one on the table.
"""
import sys
from pathlib import Path

import cv2
import numpy as np

SIZE = 768


def _noise(rng, feature, octaves=4):
    """Sum of octaves of bicubic-upsampled Gaussian noise, unit spread."""
    field = np.zeros((SIZE, SIZE), np.float32)
    for k in range(octaves):
        n = max(2, int(SIZE / (feature / 2 ** k)))
        field += cv2.resize(rng.standard_normal((n, n)).astype(np.float32), (SIZE, SIZE),
                            interpolation=cv2.INTER_CUBIC) / 2 ** k
    return field / field.std()


def marble(rng):
    x = np.arange(SIZE, dtype=np.float32)[None, :] + np.zeros((SIZE, 1), np.float32)
    veins = np.abs(np.sin((x + 40 * _noise(rng, 300, 6)) / 55.0)) ** 0.3
    grey = 0.93 - 0.28 * (1 - veins)
    return np.stack([grey, grey * 0.99, grey * 0.97], -1)


def cork(rng):
    base = 0.55 + 0.12 * _noise(rng, 6, 2)
    return np.stack([base * 0.78, base * 0.58, base * 0.38], -1)


def walnut(rng):
    y, x = np.mgrid[0:SIZE, 0:SIZE].astype(np.float32)
    phase = y / 9.0 + 3.0 * _noise(rng, 200, 3)
    for cx, cy in rng.uniform(0, SIZE, size=(3, 2)):
        r = np.hypot((x - cx) / 2.5, y - cy)
        phase += 25.0 * np.exp(-r / 40.0) * np.sin(r / 4.0)
    shade = 0.75 + 0.25 * np.sin(phase) ** 2
    return np.stack([0.36 * shade, 0.23 * shade, 0.14 * shade], -1)


def mdf(rng):
    base = 0.72 + 0.05 * _noise(rng, 3, 2) + 0.04 * _noise(rng, 120, 2)
    return np.stack([base * 0.82, base * 0.66, base * 0.48], -1)


def linoleum(rng):
    mottle = _noise(rng, 25, 3)
    base = 0.55 + 0.06 * mottle
    return np.stack([base * 0.62, base * 0.72, base * 0.64], -1)


def _desk(rng, colour):
    """A painted or melamine desk top: one colour, faintly mottled."""
    base = 1.0 + 0.04 * _noise(rng, 40, 2) + 0.02 * _noise(rng, 3, 1)
    return np.asarray(colour, np.float32)[None, None, :] * base[..., None]


def dark_desk(rng):   # darker than any training table (their darkest base colour is 0.35)
    return _desk(rng, (0.13, 0.13, 0.14))


def white_desk(rng):   # whiter than any
    return _desk(rng, (0.95, 0.95, 0.94))


def blue_grey_desk(rng):   # a hue no training table has
    return _desk(rng, (0.42, 0.48, 0.58))


MAKERS = {"marble": marble, "cork": cork, "walnut": walnut, "mdf": mdf, "linoleum": linoleum,
          "dark_desk": dark_desk, "white_desk": white_desk, "blue_grey_desk": blue_grey_desk}


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for k, (name, make) in enumerate(MAKERS.items()):
        image = np.clip(255 * make(np.random.default_rng(100 + k)), 0, 255).astype(np.uint8)
        cv2.imwrite(str(out / f"{name}.jpg"), cv2.cvtColor(image, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 92])
        print(out / f"{name}.jpg")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(Path(sys.argv[1]))
