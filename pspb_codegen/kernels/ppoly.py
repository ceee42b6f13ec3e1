"""Interoperability with SciPy."""

from __future__ import annotations


def to_ppoly(coeffs, knots, extrapolate: bool = True):
    """The trajectory as a :class:`scipy.interpolate.PPoly` in physical time.

    Parameters
    ----------
    coeffs : array (n_segments, degree + 1)
        As the kernels' ``coefficients`` returns it: ``coeffs[i, j]``
        multiplies ``(t - knots[i])**j``.
    knots : array (n_segments + 1,)
    extrapolate : bool
        Like the kernels (default), extrapolate the end segments.

    Returns
    -------
    scipy.interpolate.PPoly
        Evaluates and differentiates like the kernels; it takes a time on an
        interior knot from the right-hand segment, as they do.
    """
    import numpy as np  # here, so that importing the package (and the CLI) stays cheap
    from scipy.interpolate import PPoly

    coeffs = np.asarray(coeffs, dtype=float)
    knots = np.asarray(knots, dtype=float)
    if coeffs.ndim != 2 or coeffs.shape[0] != knots.shape[0] - 1:
        raise ValueError(f"coeffs must have shape (len(knots) - 1, degree + 1) = "
                         f"({knots.shape[0] - 1}, ...), got {coeffs.shape}")
    # PPoly wants the highest power first, one column per interval.
    return PPoly(np.ascontiguousarray(coeffs[:, ::-1].T), knots, extrapolate=extrapolate)
