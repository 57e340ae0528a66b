"""The task-parameterized teacher F(s, T), after Pervez & Lee 2017.

The forcing terms of demonstrations made at task parameters T (the trash
position (Tx, Ty), metres) are modelled by one Gaussian mixture over the
joint vector

    xi = (s, Tx, Ty, F_1, ..., F_m)

fitted by EM (scikit-learn's GaussianMixture, full covariances). For a new
(s, T) the teacher returns the GMR conditional mean E[F | s, T] (see
`dmp.gmr`). Every coordinate is standardised (zero mean, unit variance over
the training data) before EM, because s is in [0, 1], T in metres and F in
its own units; a coordinate with no spread (e.g. all demos at the same Ty)
keeps scale 1, and reg_covar (in standardised units) keeps its covariance
invertible, so task parameters spanning a line or all of 2-D both work.
"""

import json
import math
import zipfile
import zlib

import numpy as np

from .gmr import GaussianMixtureRegression
from .validation import finite_array, integer, positive

_FORMAT = "dmp.TaskParameterizedGMR/1"


class TaskParameterizedGMR:
    """GMM/GMR model of F(s, T): fit / predict / save / load.

    n_components defaults to 10. Each component is a local linear model of F
    in (s, T), so the components are spent along the phase, where F bends;
    dependence on T that is smooth over the region is carried by each
    component's linear term. With 10-25 demonstrations (10-25 distinct T)
    about ten components resolve a forcing profile of a few bumps, while
    many more start to fit single demonstrations and interpolate worse
    between them.

    reg_covar defaults to 1e-2 (standardised units: every component is at
    least 0.1 standard deviations wide in every coordinate). Each demo has
    a single T, so EM can otherwise shrink a component onto one or two demos'
    T; its regression slope in T then becomes huge and predictions between
    demonstrations go wild (seen on synthetic demos with 1e-4).

    Known limit: like any GMR it is least accurate at the edge of the data,
    e.g. at s near 1 for the demos at the corners of the T region.

    `context` (None, or a dict of JSON values) is the caller's record of what
    the demonstrations were made in, e.g. the scene their T and F belong to;
    `save` keeps it, `load` gives it back, and the teacher never reads it.
    """

    def __init__(
        self,
        n_components: int = 10,
        *,
        seed: int = 0,
        reg_covar: float = 1e-2,
        max_iter: int = 500,
    ):
        self.n_components = integer(n_components, "n_components", minimum=1)
        self.seed = integer(seed, "seed", minimum=0)
        self.reg_covar = positive(reg_covar, "reg_covar")
        self.max_iter = integer(max_iter, "max_iter", minimum=1)
        self.context: dict | None = None
        self._gmr = None

    # -- data ---------------------------------------------------------------

    @staticmethod
    def _inputs(s, T, name_s: str = "s", name_T: str = "T") -> np.ndarray:
        """(N, 3) rows (s, Tx, Ty); T may be one (2,) for all s or one per s (N, 2)."""
        s = np.atleast_1d(finite_array(s, name_s, (None,) * np.ndim(s)))
        if s.ndim != 1:
            raise ValueError(f"{name_s} must be a scalar or have shape (N,), got {s.shape}")
        T = finite_array(T, name_T, (None,) * np.ndim(T))
        if T.shape == (2,):
            T = np.broadcast_to(T, (s.size, 2))
        elif T.shape != (s.size, 2):
            raise ValueError(f"{name_T} must have shape (2,) or ({s.size}, 2), got {T.shape}")
        return np.column_stack([s, T])

    # -- verbs --------------------------------------------------------------

    def fit(self, s_list, T_list, F_list) -> "TaskParameterizedGMR":
        """Fit to demonstrations: per demo s (N,), T (2,) or (N, 2), F (N, m)."""
        if not (len(s_list) == len(T_list) == len(F_list)) or len(s_list) == 0:
            raise ValueError("s_list, T_list and F_list must be non-empty and of equal length")
        rows = []
        n_out = None
        for j, (s, T, F) in enumerate(zip(s_list, T_list, F_list)):
            x = self._inputs(s, T, f"s_list[{j}]", f"T_list[{j}]")
            F = finite_array(F, f"F_list[{j}]", (x.shape[0], n_out))
            n_out = F.shape[1]
            rows.append(np.column_stack([x, F]))
        data = np.concatenate(rows)
        if data.shape[0] < self.n_components:
            raise ValueError(
                f"need at least n_components={self.n_components} samples, got {data.shape[0]}"
            )
        mean = data.mean(axis=0)
        scale = data.std(axis=0)
        scale[scale < 1e-12 * np.maximum(1.0, np.abs(mean))] = 1.0
        from sklearn.mixture import GaussianMixture  # imported on use: ~2 s of import time

        gmm = GaussianMixture(
            n_components=self.n_components,
            covariance_type="full",
            reg_covar=self.reg_covar,
            max_iter=self.max_iter,
            random_state=self.seed,
        ).fit((data - mean) / scale)
        self._set(
            mean=mean,
            scale=scale,
            weights=gmm.weights_,
            means=gmm.means_,
            covariances=gmm.covariances_,
        )
        return self

    def _set(self, *, mean, scale, weights, means, covariances) -> None:
        self._mean = np.asarray(mean, dtype=float)
        self._scale = np.asarray(scale, dtype=float)
        self._weights = np.asarray(weights, dtype=float)
        self._means = np.asarray(means, dtype=float)
        self._covariances = np.asarray(covariances, dtype=float)
        self._gmr = GaussianMixtureRegression(
            weights=self._weights, means=self._means, covariances=self._covariances, n_inputs=3
        )

    def predict(self, s, T) -> np.ndarray:
        """E[F | s, T]: s scalar or (N,), T (2,) or (N, 2) -> (m,) or (N, m)."""
        if self._gmr is None:
            raise RuntimeError("fit or load the teacher before predict")
        if np.ndim(s) == 0 and np.shape(T) == (2,):  # one query per control tick: skip the array checks
            x = np.array([[float(s), float(T[0]), float(T[1])]])
            if not math.isfinite(x[0] @ x[0]):
                raise ValueError("s and T must be finite")
        else:
            x = self._inputs(s, T)
        z = (x - self._mean[:3]) / self._scale[:3]
        F = self._gmr.predict(z) * self._scale[3:] + self._mean[3:]
        return F[0] if np.ndim(s) == 0 else F

    def save(self, path) -> None:
        """Write the fitted model and its context to an .npz file (plain arrays and JSON, no pickle)."""
        if self._gmr is None:
            raise RuntimeError("fit the teacher before save")
        np.savez(
            path,
            format=np.array(_FORMAT),
            n_components=self.n_components,
            seed=self.seed,
            reg_covar=self.reg_covar,
            max_iter=self.max_iter,
            mean=self._mean,
            scale=self._scale,
            weights=self._weights,
            means=self._means,
            covariances=self._covariances,
            **({} if self.context is None else {"context": np.array(json.dumps(self.context))}),
        )

    @classmethod
    def load(cls, path) -> "TaskParameterizedGMR":
        """Read a model written by `save`; a ValueError names the file of anything else."""
        try:
            with open(path, "rb") as head:   # numpy takes any other file for a pickle, and says so
                magic = head.read(6)
            if magic and not magic.startswith((b"PK", b"\x93NUMPY")):
                raise ValueError("not an .npz archive (a teacher file is written by 'lwr teach')")
            archive = np.load(path, allow_pickle=False)
            if not hasattr(archive, "files"):  # a single .npy array
                raise ValueError("an .npy array, not an .npz archive")
            with archive as f:
                if "format" not in f.files or str(f["format"]) != _FORMAT:
                    raise ValueError(f"not a {_FORMAT} file (written by 'lwr teach')")
                teacher = cls(
                    int(f["n_components"]),
                    seed=int(f["seed"]),
                    reg_covar=float(f["reg_covar"]),
                    max_iter=int(f["max_iter"]),
                )
                arrays = {name: _real(f[name], name) for name in ("mean", "scale", "weights", "means", "covariances")}
                context = _context(f["context"]) if "context" in f.files else None
            k, n = teacher.n_components, arrays["mean"].size
            for name, shape in (("mean", (n,)), ("scale", (n,)), ("weights", (k,)), ("means", (k, n)),
                                ("covariances", (k, n, n))):
                finite_array(arrays[name], name, shape)
            if n < 4:
                raise ValueError(f"{n} coordinates; the teacher's are s, Tx, Ty and at least one forcing term")
            if not (np.all(arrays["scale"] > 0) and np.all(arrays["weights"] > 0)):
                raise ValueError("scale and weights must be positive")
            teacher._set(**arrays)
            teacher.context = context
        # a truncated or foreign file fails in numpy's zip reader (a damaged header can claim an
        # unsupported zip version), a missing entry, a cast or the Cholesky factorisation of a
        # covariance (LinAlgError is a ValueError)
        except (OSError, EOFError, KeyError, TypeError, ValueError, OverflowError, NotImplementedError,
                zipfile.BadZipFile, zlib.error, RecursionError) as exc:   # OverflowError: an integer field of inf;
            # RecursionError: a context nested too deep for json
            raise ValueError(f"teacher file {path}: {' '.join(str(exc).split())}") from None
        return teacher


def _real(entry: np.ndarray, name: str) -> np.ndarray:
    """A saved array as floats; one of complex (or other) numbers is refused, not cut to its real part."""
    if entry.dtype.kind not in "fiu":
        raise ValueError(f"{name} holds {entry.dtype} values, not real numbers")
    return np.asarray(entry, dtype=float)


def _context(entry: np.ndarray) -> dict:
    """The saved context: a JSON object (json.JSONDecodeError is a ValueError)."""
    if entry.dtype.kind != "U" or entry.ndim != 0:
        raise ValueError("context must be one JSON string")
    context = json.loads(str(entry))
    if not isinstance(context, dict):
        raise ValueError("context must be a JSON object")
    return context
