"""Type stubs of the Rust extension module. Use the functions of :mod:`hymesh`: these take flat
buffers that the package's Python layer has checked and shaped."""

from typing_extensions import Buffer
from typing import Any

__version__: str

def encode(
    positions: Buffer,
    frames: int,
    vertices: int,
    triangles: Buffer,
    max_error: float | None = None,
    max_error_pct: float | None = None,
    keyframe_interval: int = 0,
    mode: str = "best",
    frame_rate: float | None = None,
    start_frame: float | None = None,
) -> bytes: ...
def encode_file(
    input: str,
    output: str,
    max_error: float | None = None,
    max_error_pct: float | None = None,
    keyframe_interval: int = 0,
    mode: str = "best",
    mesh: str | None = None,
    animation: str | None = None,
    fps: float | None = None,
) -> dict[str, Any]: ...
def read_animation(
    path: str, mesh: str | None = None, animation: str | None = None, fps: float | None = None
) -> tuple[bytearray, int, int, bytearray, float | None, float | None]: ...
def verify(
    path: str | None = None,
    data: Buffer | None = None,
    original: str | None = None,
    mesh: str | None = None,
    positions: Buffer | None = None,
    frames: int = 0,
    vertices: int = 0,
    animation: str | None = None,
    fps: float | None = None,
    max_memory: int | None = None,
) -> str: ...

class Decoder:
    @staticmethod
    def open(path: str, max_memory: int | None = None) -> Decoder: ...
    @staticmethod
    def from_bytes(data: Buffer, max_memory: int | None = None) -> Decoder: ...
    def info(self) -> dict[str, Any]: ...
    def triangles(self) -> bytearray: ...
    def frame(self, index: int) -> bytearray: ...
    def decode_all(self) -> bytearray: ...

class StreamEncoder:
    def __init__(
        self,
        path: str | None,
        triangles: Buffer,
        first_frame: Buffer,
        vertices: int,
        max_error: float | None = None,
        max_error_pct: float | None = None,
        keyframe_interval: int = 0,
        mode: str = "best",
        magnitude_limit: float | None = None,
    ) -> None: ...
    def push_frame(self, frame: Buffer, vertices: int) -> None: ...
    def frames(self) -> int: ...
    def finish(self) -> bytes | None: ...
    def abort(self) -> None: ...
