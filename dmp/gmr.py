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
        # both per-component maps of (x - mu_I) stacked, so one batched product gives the whitened
        # distance and the local regression: a 500 Hz caller pays numpy's per-call cost once, not twice
        self._maps_t = np.ascontiguousarray(np.transpose(np.concatenate([whiten, regression], axis=1), (0, 2, 1)))
        self._mu_in = means[:, None, i]
        self._mu_out = means[:, None, o]
        log_det = 2.0 * np.log(np.diagonal(chol, axis1=1, axis2=2)).sum(axis=1)
        # The 2 pi normalisation is common to all components and cancels in h_k.
        self._log_prior = (np.log(weights) - 0.5 * log_det)[:, None]
        self.n_inputs = n_inputs
        self.n_outputs = n_features - n_inputs

    def _maps(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(h (n_components, N), local means (n_components, N, n_outputs)) for x (N, n_inputs)."""
        mapped = (x[None, :, :] - self._mu_in) @ self._maps_t  # (K, N, n_inputs + n_outputs)
        z = mapped[:, :, : self.n_inputs]
        log_h = self._log_prior - 0.5 * (z * z).sum(axis=2)
        h = np.exp(log_h - log_h.max(axis=0))
        return h / h.sum(axis=0), self._mu_out + mapped[:, :, self.n_inputs:]

    def responsibilities(self, x: np.ndarray) -> np.ndarray:
        """h_k(x) for x (N, n_inputs) -> (n_components, N), columns summing to 1."""
        return self._maps(x)[0]

    def predict(self, x: np.ndarray) -> np.ndarray:
        """E[y | x] for x (N, n_inputs) -> (N, n_outputs)."""
        h, local = self._maps(x)
        return (h[:, :, None] * local).sum(axis=0)
