"""Calibration boards: plain chessboards and ChArUco boards, and why a view shows none.

``--board`` texts (:func:`parse_board`):

- ``chessboard:COLSxROWS:SQUARE_MM``: inner corners, like ``--pattern`` (the default board,
  ``chessboard:9x7:1``); every corner must be in view.
- ``charuco:COLSxROWS:SQUARE_MM:MARKER_MM:DICT``: squares (OpenCV's ``CharucoBoard``), e.g.
  ``charuco:5x7:40:20:DICT_6X6_250``; partial views are used (each marker identifies its
  corners).

A view without a usable board says why (:func:`detect`): board not found, board cut by the
frame's edge, too blurred, corners too close to the edge, or (ChArUco) markers of another
dictionary.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rcmcal.errors import RcmcalError

#: Most inner corners (or squares) per side a board may have.
MAX_BOARD_SIDE = 200
#: Smallest and largest square (and marker) of a board (mm): a printed board's squares lie
#: between a tenth of a millimetre and a metre; beyond them, a typo (OpenCV fails on 1e300).
MIN_SQUARE_MM, MAX_SQUARE_MM = 0.1, 1000.0
#: Fewest ChArUco corners a view needs (not all on one line).
MIN_CHARUCO_CORNERS = 6
#: A corner nearer the frame's edge than this (px, beyond the refinement window) is refused.
EDGE_MARGIN_PX = 2
#: Variance of the Laplacian (8-bit image) below which a view without a board is "too blurred".
BLUR_VARIANCE = 15.0


class BoardError(RcmcalError):
    """A board description that cannot be used."""


@dataclass(frozen=True)
class BoardSpec:
    """A calibration board. ``cols`` x ``rows``: inner corners (chessboard) or squares
    (ChArUco); ``square_mm``, ``marker_mm``: sizes; ``dictionary``: the ArUco dictionary's
    name (ChArUco only)."""

    kind: str
    cols: int
    rows: int
    square_mm: float
    marker_mm: float = 0.0
    dictionary: str = ""

    @property
    def label(self) -> str:
        """How messages name the board (``9x7 chessboard``, ``5x7 ChArUco``)."""
        return f"{self.cols}x{self.rows} " + ("ChArUco" if self.kind == "charuco" else "board")

    def text(self) -> str:
        """The ``--board`` text of this board."""
        if self.kind == "charuco":
            return (
                f"charuco:{self.cols}x{self.rows}:{self.square_mm:g}:{self.marker_mm:g}:"
                f"{self.dictionary}"
            )
        return f"chessboard:{self.cols}x{self.rows}:{self.square_mm:g}"

    def centre_m(self) -> tuple[float, float]:
        """The board's centre in its own coordinates (m): where the pixel size is given."""
        s = self.square_mm * 1e-3
        if self.kind == "charuco":  # corners run from one square in
            return ((self.cols - 2) * s / 2 + s, (self.rows - 2) * s / 2 + s)
        return ((self.cols - 1) * s / 2, (self.rows - 1) * s / 2)


def _size(text: str, whole: str) -> tuple[int, int]:
    try:
        cols, rows = (int(v) for v in str(text).lower().replace("*", "x").split("x"))
    except ValueError:
        raise BoardError(f"board size must look like 9x7, got {text!r} in {whole!r}") from None
    if min(cols, rows) < 2 or max(cols, rows) > MAX_BOARD_SIDE:
        raise BoardError(f"board size {text!r} must be 2 to {MAX_BOARD_SIDE} a side")
    return cols, rows


def _mm(text: str, what: str, whole: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise BoardError(f"{what} must be a number of mm, got {text!r} in {whole!r}") from None
    if not (np.isfinite(value) and MIN_SQUARE_MM <= value <= MAX_SQUARE_MM):
        raise BoardError(
            f"{what} must lie between {MIN_SQUARE_MM:g} and {MAX_SQUARE_MM:g} mm, got {text!r}"
        )
    return value


def parse_board(text: str) -> BoardSpec:
    """A :class:`BoardSpec` from ``chessboard:COLSxROWS:SQUARE_MM`` or
    ``charuco:COLSxROWS:SQUARE_MM:MARKER_MM:DICT``."""
    parts = str(text).split(":")
    kind = parts[0].lower()
    if kind == "chessboard" and len(parts) == 3:
        cols, rows = _size(parts[1], text)
        return BoardSpec("chessboard", cols, rows, _mm(parts[2], "the square size", text))
    if kind == "charuco" and len(parts) == 5:
        cols, rows = _size(parts[1], text)
        square = _mm(parts[2], "the square size", text)
        marker = _mm(parts[3], "the marker size", text)
        if marker >= square:
            raise BoardError(f"the marker ({marker:g} mm) must be smaller than the square")
        _dictionary(parts[4])
        return BoardSpec("charuco", cols, rows, square, marker, parts[4].upper())
    raise BoardError(
        f"--board must be chessboard:COLSxROWS:SQUARE_MM or "
        f"charuco:COLSxROWS:SQUARE_MM:MARKER_MM:DICT, got {text!r}"
    )


def _dictionary(name: str) -> object:
    import cv2

    key = str(name).upper()
    if not key.startswith("DICT_") or not hasattr(cv2.aruco, key):
        raise BoardError(f"unknown ArUco dictionary {name!r} (e.g. DICT_6X6_250, DICT_4X4_50)")
    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, key))


@dataclass(frozen=True)
class BoardView:
    """One view's board: object points (N, 3) m in the board's frame, image points (N, 2) px."""

    object_points: np.ndarray
    image_points: np.ndarray


def detect(board: BoardSpec, gray: np.ndarray, subpix_half: int | None = None) -> BoardView | str:
    """The board in a grey 8-bit image, or why there is none (a short reason).

    ``subpix_half``: a chessboard's corner refinement half-window (px; OpenCV's calibration
    sample uses 11, a 23 x 23 window); None: sized from the corner spacing."""
    if board.kind == "charuco":
        return _detect_charuco(board, gray)
    return _detect_chessboard(board, gray, subpix_half)


# -- chessboards ---------------------------------------------------------------------------------


def _detect_chessboard(
    board: BoardSpec, gray: np.ndarray, subpix_half: int | None = None
) -> BoardView | str:
    pattern = (board.cols, board.rows)
    found = find_chessboard(gray, pattern, subpix_half)
    if found is None:
        return _why_no_chessboard(board, gray)
    corners, half = found
    h, w = gray.shape
    margin = half + EDGE_MARGIN_PX
    if (
        corners[:, 0].min() < margin
        or corners[:, 1].min() < margin
        or corners[:, 0].max() > w - 1 - margin
        or corners[:, 1].max() > h - 1 - margin
    ):
        return "corners too close to the frame's edge"
    s = board.square_mm * 1e-3
    obj = np.zeros((board.cols * board.rows, 3))
    obj[:, :2] = np.mgrid[0 : board.cols, 0 : board.rows].T.reshape(-1, 2) * s
    return BoardView(obj, corners)


def _reduced(gray: np.ndarray, side_px: float = 1200.0) -> tuple[np.ndarray, float]:
    """A copy at most ``side_px`` on its longer side, and its scale."""
    import cv2

    scale = min(1.0, side_px / max(gray.shape))
    if scale == 1.0:
        return gray, scale
    return cv2.resize(gray, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA), scale


def _find(small: np.ndarray, pattern: tuple[int, int]) -> np.ndarray | None:
    import cv2

    if min(small.shape) < 4 * (max(pattern) + 1):
        return None  # too small to hold the board
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    try:
        ok, corners = cv2.findChessboardCorners(small, pattern, flags=flags)
    except cv2.error:
        ok = False
    if not ok:
        try:
            ok, corners = cv2.findChessboardCornersSB(
                small, pattern, flags=cv2.CALIB_CB_NORMALIZE_IMAGE
            )
        except cv2.error:
            ok = False
    return corners.reshape(-1, 2).astype(np.float64) if ok and corners is not None else None


def find_chessboard(
    gray: np.ndarray, pattern: tuple[int, int], half: int | None = None
) -> tuple[np.ndarray, int] | None:
    """Sub-pixel inner corners (N, 2) of a chessboard, OpenCV's order, and the refinement
    half-window (px); or None.

    The board is found on a reduced copy (fast), then every corner is refined at full
    resolution (``cornerSubPix``, half-window ``half`` px, default sized from the corner
    spacing).
    """
    import cv2

    if gray.ndim != 2 or min(gray.shape) < 4 * (max(pattern) + 1):
        return None  # too small to hold the board
    small, scale = _reduced(gray)
    pts = _find(small, pattern)
    if pts is None:
        return None
    # pixel centres: (x + 0.5) / scale - 0.5 maps reduced to full-resolution coordinates
    pts = (pts + 0.5) / scale - 0.5
    grid = pts.reshape(pattern[1], pattern[0], 2)
    spacing = min(
        float(np.median(np.linalg.norm(np.diff(grid, axis=1), axis=2))),
        float(np.median(np.linalg.norm(np.diff(grid, axis=0), axis=2))),
    )
    if half is None:
        half = int(max(3, min(0.3 * spacing, 40)))
    crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-5)
    refined = cv2.cornerSubPix(
        gray, pts.astype(np.float32).reshape(-1, 1, 2), (half, half), (-1, -1), crit
    )
    return refined.reshape(-1, 2).astype(np.float64), half


def _why_no_chessboard(board: BoardSpec, gray: np.ndarray) -> str:
    """Board cut by the frame's edge (a smaller part of it is found, near the edge), too
    blurred, or not found. One quick search for the part (a reduced copy, OpenCV's
    sector-based detector)."""
    import cv2

    small, _ = _reduced(gray, 600.0)
    h, w = small.shape
    cols, rows = max(3, board.cols - 2), max(3, board.rows - 2)
    if min(h, w) < 4 * (max(board.cols, board.rows) + 1):
        return f"no {board.label} found (the image is too small to hold it)"
    try:
        ok, pts = cv2.findChessboardCornersSB(
            small, (cols, rows), flags=cv2.CALIB_CB_NORMALIZE_IMAGE
        )
    except cv2.error:
        ok = False
    if ok and pts is not None:
        pts = pts.reshape(rows, cols, 2)
        spacing = float(np.median(np.linalg.norm(np.diff(pts, axis=1), axis=2)))
        p = pts.reshape(-1, 2)
        near = min(p[:, 0].min(), p[:, 1].min(), w - p[:, 0].max(), h - p[:, 1].max())
        if near < 2.5 * spacing:
            return f"{board.label} cut by the frame's edge (part of it found)"
        return f"{board.label} not found whole (part of it found: hidden, or the pattern size?)"
    sharpness = float(cv2.Laplacian(small, cv2.CV_64F).var())
    if sharpness < BLUR_VARIANCE:
        return f"no {board.label} found: too blurred (sharpness {sharpness:.1f})"
    return f"no {board.label} found"


# -- ChArUco ------------------------------------------------------------------------------------


def _charuco_board(board: BoardSpec) -> object:
    import cv2

    return cv2.aruco.CharucoBoard(
        (board.cols, board.rows),
        board.square_mm * 1e-3,
        board.marker_mm * 1e-3,
        _dictionary(board.dictionary),
    )


def _detect_charuco(board: BoardSpec, gray: np.ndarray) -> BoardView | str:
    import cv2

    cboard = _charuco_board(board)
    detector = cv2.aruco.CharucoDetector(cboard)
    corners, ids, markers, _ = detector.detectBoard(gray)
    if ids is None or len(ids) < MIN_CHARUCO_CORNERS:
        if not markers:
            other = _other_dictionary(gray, board.dictionary)
            if other:
                return f"markers of {other} found, not of {board.dictionary}"
            sharpness = float(cv2.Laplacian(_reduced(gray)[0], cv2.CV_64F).var())
            if sharpness < BLUR_VARIANCE:
                return f"no {board.label} found: too blurred (sharpness {sharpness:.1f})"
            return f"no {board.label} found (no {board.dictionary} markers)"
        n = 0 if ids is None else len(ids)
        return f"{board.label}: only {n} corners found (at least {MIN_CHARUCO_CORNERS})"
    obj = np.asarray(cboard.getChessboardCorners(), float)[ids.ravel()]
    img = corners.reshape(-1, 2).astype(np.float64)
    # all on one line: no homography, no pose
    centred = obj[:, :2] - obj[:, :2].mean(axis=0)
    if np.linalg.svd(centred, compute_uv=False)[-1] < 1e-9:
        return f"{board.label}: corners found all on one line"
    h, w = gray.shape
    keep = (img[:, 0] >= EDGE_MARGIN_PX) & (img[:, 1] >= EDGE_MARGIN_PX)
    keep &= (img[:, 0] <= w - 1 - EDGE_MARGIN_PX) & (img[:, 1] <= h - 1 - EDGE_MARGIN_PX)
    if keep.sum() < MIN_CHARUCO_CORNERS:
        return "corners too close to the frame's edge"
    return BoardView(obj[keep], img[keep])


#: Dictionaries tried when a ChArUco view shows no marker of the given one.
COMMON_DICTIONARIES = (
    "DICT_4X4_50",
    "DICT_5X5_100",
    "DICT_6X6_250",
    "DICT_7X7_250",
    "DICT_ARUCO_ORIGINAL",
    "DICT_APRILTAG_36h11",
)


def _other_dictionary(gray: np.ndarray, given: str) -> str | None:
    """A common dictionary whose markers the image shows (at least 3), if not the given one."""
    import cv2

    for name in COMMON_DICTIONARIES:
        if name == given:
            continue
        detector = cv2.aruco.ArucoDetector(_dictionary(name))
        _, ids, _ = detector.detectMarkers(gray)
        if ids is not None and len(ids) >= 3:
            return name
    return None
