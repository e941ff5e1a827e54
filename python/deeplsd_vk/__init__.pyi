# Type stubs of deeplsd_vk (docs/python.md).
from typing import List, NamedTuple, Optional, Sequence, Tuple

import numpy as np

__version__: str

class Error(Exception): ...
class UsageError(Error, ValueError): ...
class InputError(Error, ValueError): ...
class DeviceError(Error, RuntimeError): ...
class InternalError(Error, RuntimeError): ...

class Detection(NamedTuple):
    lines: np.ndarray  # float32 N x 2 x 2, (x, y)
    scores: np.ndarray  # float32 N
    df: Optional[np.ndarray]  # float32 H x W with fields=True
    af: Optional[np.ndarray]

class Detector:
    def __init__(
        self,
        weights: Optional[str] = ...,
        device: str = ...,
        *,
        grad_thresh: float = ...,
        grad_nfa: bool = ...,
        nfa_sigma: float = ...,
        faint_edges: bool = ...,
        faint_min_length: float = ...,
        faint_min_score: float = ...,
        valley_max_df: float = ...,
        filter_image_angle: bool = ...,
        reference_pipeline: bool = ...,
        filtering: str = ...,
        multiscale: bool = ...,
        scales: Sequence[float] = ...,
        max_side: int = ...,
        min_length: float = ...,
        max_lines: int = ...,
        rank: str = ...,
        memory_limit: int = ...,
        threads: int = ...,
        refine: bool = ...,
        refine_vps: bool = ...,
        df_fit: bool = ...,
        grad_fit: bool = ...,
        extend_ends: bool = ...,
        verbose: bool = ...,
    ) -> None: ...
    @classmethod
    def reference(cls, weights: Optional[str] = ..., device: str = ..., **options: object) -> Detector: ...
    @property
    def options(self) -> dict: ...
    @property
    def backend(self) -> str: ...
    def detect(self, image: np.ndarray, fields: bool = ...) -> Detection: ...
    def detect_batch(self, images: Sequence[np.ndarray], fields: bool = ...) -> List[Detection]: ...

def lsd(
    img: np.ndarray,
    scale: float = ...,
    sigma_scale: float = ...,
    density_th: float = ...,
    gradnorm: Optional[np.ndarray] = ...,
    gradangle: Optional[np.ndarray] = ...,
    grad_nfa: bool = ...,
) -> np.ndarray: ...
def lsd_classic(
    img: np.ndarray,
    scale: float = ...,
    sigma_scale: float = ...,
    quant: float = ...,
    ang_th: float = ...,
    log_eps: float = ...,
    density_th: float = ...,
    n_bins: int = ...,
) -> np.ndarray: ...
def refine(
    lines: np.ndarray,
    image: Optional[np.ndarray],
    df: np.ndarray,
    af: np.ndarray,
    preset: str = ...,
    use_vps: bool = ...,
    lambda_df: Optional[float] = ...,
    lambda_angle: Optional[float] = ...,
    lambda_vp: Optional[float] = ...,
    vp_threshold: float = ...,
    df_fit: bool = ...,
    grad_fit: bool = ...,
    threads: int = ...,
    seed: int = ...,
) -> Tuple[np.ndarray, np.ndarray, np.ndarray]: ...
def vanishing_points(
    lines: np.ndarray, threshold: float = ..., min_support: int = ..., max_vps: int = ..., seed: int = ...
) -> Tuple[np.ndarray, np.ndarray]: ...
def imread(path: str) -> np.ndarray: ...
def default_model_path() -> str: ...
