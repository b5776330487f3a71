"""The error measure of the validation (Eq. 75)."""
import numpy as np


def relative_error(w: np.ndarray, w_bench: np.ndarray) -> np.ndarray:
    """e(x) = sum_t |w_bench - w| / sum_t |w_bench| for fields shaped (time, node)."""
    return np.abs(w_bench - w).sum(axis=0) / np.abs(w_bench).sum(axis=0)
