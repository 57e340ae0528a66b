"""Gaussian mixture regression: the conditional mean of an output block given an input block.

For a mixture with weights pi_k, means (mu_I, mu_O)_k and covariances
[[S_II, S_IO], [S_OI, S_OO]]_k over the joint vector (x, y):

    h_k(x)   = pi_k N(x; mu_I,k, S_II,k) / sum_j pi_j N(x; mu_I,j, S_II,j)
    E[y | x] = sum_k h_k(x) (mu_O,k + S_OI,k S_II,k^-1 (x - mu_I,k))

Each component is a local linear model of y in x; the responsibilities h_k
blend them smoothly.
"""

import numpy as np


class GaussianMixtureRegression:
    """E[y | x] for a fixed mixture; the first `n_inputs` coordinates are x, the rest y."""

    def __init__(self, *, weights, means, covariances, n_inputs: int):
        weights = np.asarray(weights, dtype=float)
        means = np.asarray(means, dtype=float)
        covariances = np.asarray(covariances, dtype=float)
        n_components, n_features = means.shape
        if weights.shape != (n_components,):
            raise ValueError(f"weights must have shape ({n_components},), got {weights.shape}")
        if covariances.shape != (n_components, n_features, n_features):
            raise ValueError(
                f"covariances must have shape {(n_components, n_features, n_features)}, "
                f"got {covariances.shape}"
            )
        if not 0 < n_inputs < n_features:
            raise ValueError(f"n_inputs must be in 1..{n_features - 1}, got {n_inputs}")
        i = slice(0, n_inputs)
        o = slice(n_inputs, n_features)
        s_ii = covariances[:, i, i]
        s_io = covariances[:, i, o]
        chol = np.linalg.cholesky(s_ii)
        # whiten(x - mu) = L^-1 (x - mu), so |whiten|^2 is the Mahalanobis distance.
        whiten = np.linalg.inv(chol)
        regression = np.transpose(np.linalg.solve(s_ii, s_io), (0, 2, 1))
        mu_in, mu_out = means[:, i], means[:, o]
        # Every component's two maps of x are affine: sqrt(1/2) L^-1 (x - mu_I) (its squared norm is
        # half the Mahalanobis distance) and mu_O + S_OI S_II^-1 (x - mu_I). Stacked into one matrix
        # and one offset, a single product x @ A + b gives them all: a 500 Hz caller pays numpy's
        # per-call cost a few times per query, not once per step of the formula.
        maps = np.concatenate([np.sqrt(0.5) * whiten, regression], axis=1)  # (K, n_in + n_out, n_in)
        offsets = np.concatenate([np.zeros_like(mu_in), mu_out], axis=1) - np.einsum("kij,kj->ki", maps, mu_in)
        self._n_components = n_components
        self._A = np.ascontiguousarray(maps.reshape(-1, n_inputs).T)  # (n_in, K (n_in + n_out))
        self._b = offsets.reshape(-1)
        log_det = 2.0 * np.log(np.diagonal(chol, axis1=1, axis2=2)).sum(axis=1)
        # The 2 pi normalisation is common to all components and cancels in h_k.
        self._log_prior = np.log(weights) - 0.5 * log_det
        self.n_inputs = n_inputs

    def _maps(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Unnormalised h (N, n_components) and local means (N, n_components, n_outputs) for x (N, n_inputs)."""
        mapped = (x @ self._A + self._b).reshape(x.shape[0], self._n_components, -1)
        z = mapped[:, :, : self.n_inputs]
        log_h = self._log_prior - (z * z).sum(axis=2)
        return np.exp(log_h - log_h.max(axis=1, keepdims=True)), mapped[:, :, self.n_inputs:]

    def responsibilities(self, x: np.ndarray) -> np.ndarray:
        """h_k(x) for x (N, n_inputs) -> (n_components, N), columns summing to 1."""
        h = self._maps(x)[0]
        return (h / h.sum(axis=1, keepdims=True)).T

    def predict(self, x: np.ndarray) -> np.ndarray:
        """E[y | x] for x (N, n_inputs) -> (N, n_outputs)."""
        h, local = self._maps(x)
        return (h[:, None, :] @ local)[:, 0, :] / h.sum(axis=1, keepdims=True)
