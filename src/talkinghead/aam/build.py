"""Building the AAM with menpofit on annotated frames (:func:`build_aam`), streamed in
batches, and what else is learned from the training frames: the mean pose and background,
the plate, the detector-box relation and the lost-track threshold.
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence

import cv2
import numpy as np

from talkinghead import detection, plate
from talkinghead.aam.fitter import error_at_shape
from talkinghead.aam.geometry import apply_similarity, face_hull_mask
from talkinghead.aam.model import (
    DEFAULTS,
    FaceModel,
    as_menpo_image,
    menpofit_arrays,
    pose_of_landmarks,
)
from talkinghead.errors import InputError
from talkinghead.landmarks import N_POINTS


def _check_shapes(shapes) -> np.ndarray:
    shapes = np.asarray(shapes, dtype=float)
    if shapes.ndim != 3 or shapes.shape[1:] != (N_POINTS, 2):
        raise InputError(f"shapes must be (n, {N_POINTS}, 2), got {shapes.shape}")
    return shapes


def _check_frames_shapes(
    frames: Iterable[np.ndarray], shapes: np.ndarray
) -> Iterator[tuple[int, np.ndarray, np.ndarray]]:
    """Pair each frame with its shape as the frames stream in, checking both: yields
    ``(i, frame (H, W, 3) uint8, shape (68, 2))``; one clear error at the first bad frame, and
    if there are more or fewer frames than shapes."""
    from talkinghead.landmarks import validate_shape

    size = None
    i = -1
    for i, frame in enumerate(frames):
        if i >= len(shapes):
            raise InputError(f"more frames than the {len(shapes)} shapes")
        frame = np.asarray(frame)
        if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
            raise InputError(
                f"frame {i}: expected an RGB uint8 (H, W, 3) array, got {frame.dtype} {frame.shape}"
            )
        if size is None:
            size = frame.shape[:2]
        elif frame.shape[:2] != size:
            raise InputError(f"frame {i}: size {frame.shape[:2]} differs from frame 0's {size}")
        validate_shape(shapes[i], size, where=f"training shape {i}")
        yield i, frame, shapes[i]
    if i + 1 != len(shapes):
        raise InputError(f"{i + 1} frames but {len(shapes)} shapes")


def _face_crop_box(shape: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)`` (x, y) pixel corners of the crop around a face (30 % margin)."""
    low = np.maximum(np.floor(shape.min(axis=0) - 0.3 * np.ptp(shape, axis=0)), 0).astype(int)
    high = np.ceil(shape.max(axis=0) + 0.3 * np.ptp(shape, axis=0)).astype(int)
    return low, high


class _TextureMoments:
    """Running mean and sum of squared deviations of vectors (Chan et al.'s pairwise update),
    so the total variance of all samples is known without keeping them."""

    def __init__(self) -> None:
        self.n = 0
        self.mean: np.ndarray | None = None
        self.m2 = 0.0

    def add(self, block: np.ndarray) -> None:
        block = np.asarray(block, dtype=np.float64)
        n_b = len(block)
        if n_b == 0:
            return
        mean_b = block.mean(axis=0)
        m2_b = float(np.sum((block - mean_b) ** 2))
        if self.mean is None:
            self.n, self.mean, self.m2 = n_b, mean_b, m2_b
            return
        n = self.n + n_b
        delta = mean_b - self.mean
        self.m2 += m2_b + float(delta @ delta) * self.n * n_b / n
        self.mean = self.mean + delta * (n_b / n)
        self.n = n

    def total_variance(self) -> float:
        """Sum over dimensions of the sample variance (``n - 1`` normalisation, as menpo's)."""
        return self.m2 / max(self.n - 1, 1)


class _PendingPCA:
    """A menpo PCA model whose increments and trims run, in the order asked, on an
    executor's thread (one batch of samples waits at most): the build's next batch is
    warped meanwhile. :meth:`wait` gives the model once all that was asked has run."""

    def __init__(self, model, executor) -> None:
        self.model = model
        self.executor = executor
        self.pending: list = []

    def increment(self, samples, **kwargs) -> None:
        self.wait()
        self.pending.append(self.executor.submit(self.model.increment, samples, **kwargs))

    def trim_components(self, n: int) -> None:
        self.pending.append(self.executor.submit(self.model.trim_components, n))

    def wait(self):
        for future in self.pending:
            future.result()
        self.pending = []
        return self.model


def _streaming_aam_class():
    """menpofit's :class:`HolisticAAM` with its incremental build made exact where it is not:
    every scale's shapes are recorded and the shape models rebuilt on all of them at the end
    (menpofit's increment aligns each batch on its own), and the total variance of the warped
    textures is accumulated (the incremental PCA's ``original_variance`` sums eigenvalues
    trimmed at different sample counts). With an ``executor`` (a single-thread one), the
    appearance models are incremented on its thread (:class:`_PendingPCA`)."""
    from menpofit.aam import HolisticAAM

    class StreamingHolisticAAM(HolisticAAM):
        def __init__(self, *args, executor=None, **kwargs):
            self._shapes_seen: dict[int, list] = {}
            self._moments: dict[int, _TextureMoments] = {}
            self._executor = executor
            super().__init__(*args, **kwargs)

        def _build_shape_model(self, shapes, scale_index):
            self._shapes_seen.setdefault(scale_index, []).extend(shapes)
            return super()._build_shape_model(shapes, scale_index)

        def _increment_shape_model(self, shapes, scale_index, forgetting_factor=None):
            self._shapes_seen[scale_index].extend(shapes)

        def _warp_images(self, images, shapes, reference_shape, scale_index, prefix, verbose):
            warped = super()._warp_images(
                images, shapes, reference_shape, scale_index, prefix, verbose
            )
            moments = self._moments.setdefault(scale_index, _TextureMoments())
            moments.add(np.array([w.as_vector() for w in warped]))
            models = self.appearance_models
            if self._executor is not None and scale_index < len(models):  # an increment next
                if not isinstance(models[scale_index], _PendingPCA):
                    models[scale_index] = _PendingPCA(models[scale_index], self._executor)
            return warped

        def finish(self):
            """Rebuild the shape models on all shapes; return a plain :class:`HolisticAAM`
            and the total texture variance of every scale."""
            self.appearance_models = [
                m.wait() if isinstance(m, _PendingPCA) else m for m in self.appearance_models
            ]
            for j, shapes in sorted(self._shapes_seen.items()):
                self.shape_models[j] = super()._build_shape_model(shapes, j)
            totals = [self._moments[j].total_variance() for j in range(self.n_scales)]
            plain = HolisticAAM.__new__(HolisticAAM)
            plain.__dict__.update(
                {
                    k: v
                    for k, v in vars(self).items()
                    if k not in ("_shapes_seen", "_moments", "_executor")
                }
            )
            return plain, totals

    return StreamingHolisticAAM


class _BackgroundMean:
    """Per-pixel mean of frames outside their faces, accumulated one frame at a time."""

    def __init__(self) -> None:
        self.total: np.ndarray | None = None
        self.count: np.ndarray | None = None

    def add(self, frame: np.ndarray, shape: np.ndarray) -> None:
        size = frame.shape[:2]
        if self.total is None:  # integer sums: exact, as float sums of integers are
            self.total = np.zeros(size + (3,), np.int64)
            self.count = np.zeros(size, np.int64)
        outside = ~face_hull_mask(shape, size)
        self.total += frame * outside[..., None]  # uint8: 0 inside the face, else the pixel
        self.count += outside

    def mean(self) -> np.ndarray:
        """``(H, W, 3)`` uint8, pixels never outside a face filled by inpainting."""
        count = self.count
        mean = np.where(count[..., None] > 0, self.total / np.maximum(count, 1)[..., None], 0.0)
        mean = np.clip(np.round(mean), 0, 255).astype(np.uint8)
        holes = (count == 0).astype(np.uint8)
        if holes.any() and not holes.all():
            mean = cv2.inpaint(mean, holes, 5, cv2.INPAINT_TELEA)
        return mean


def _prefetched(items: Iterator, depth: int) -> Iterator:
    """``items`` produced in a background thread up to ``depth`` ahead, yielded in their
    order; an exception of the producer is raised here, in the consumer."""
    import queue
    import threading

    buffer: queue.Queue = queue.Queue(maxsize=depth)
    stop = threading.Event()
    end = object()

    def put(entry) -> bool:
        while not stop.is_set():
            try:
                buffer.put(entry, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def produce() -> None:
        try:
            for item in items:
                if not put((None, item)):
                    return
            put((None, end))
        except BaseException as exc:  # handed to the consumer
            put((exc, None))

    thread = threading.Thread(target=produce, name="aam-frames", daemon=True)
    thread.start()
    try:
        while True:
            exc, item = buffer.get()
            if exc is not None:
                raise exc
            if item is end:
                return
            yield item
    finally:
        stop.set()
        thread.join()


def _one_blas_thread(threads: int):
    """For a build on ``threads`` > 1: a context of one BLAS thread (OpenBLAS's own threads
    deadlock when two threads call it and a third forks, as the frames' ffmpeg is started);
    for ``threads=1``, one that changes nothing."""
    if threads <= 1:
        return contextlib.nullcontext()
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1, user_api="blas")


def _spread_picks(n: int, k: int) -> np.ndarray:
    """Up to ``k`` distinct indices spread evenly over ``range(n)``."""
    return np.unique(np.linspace(0, n - 1, min(n, max(int(k), 1))).round().astype(int))


def build_aam(
    frames: Iterable[np.ndarray],
    shapes: np.ndarray,
    *,
    n_shape: int = DEFAULTS["n_shape"],
    n_appearance: int = DEFAULTS["n_appearance"],
    scales: Sequence[float] = DEFAULTS["scales"],
    diagonal: float | None = DEFAULTS["diagonal"],
    detector_frames: int = DEFAULTS["detector_frames"],
    detector: Callable[[np.ndarray], np.ndarray | None] = detection.detect_face,
    batch_size: int | None = DEFAULTS["batch_size"],
    working_components: int | None = DEFAULTS["working_components"],
    threads: int = 1,
    verbose: bool = False,
) -> FaceModel:
    """Build the AAM on annotated RGB ``uint8`` frames and their ``(F, 68, 2)`` shapes.

    menpofit's :class:`HolisticAAM` (colour, no features, piecewise-affine warp) is
    built at ``scales``, the fraction of variance kept by the first ``n_shape`` /
    ``n_appearance`` components is recorded, then the models are trimmed to them.
    ``diagonal`` (pixels) sets the size of the reference frame (``None``: the mean face size
    of the frames). Also learned from the training frames: the mean pose, the mean
    background, the map from detector boxes to an initial shape (``detector`` run on up to
    ``detector_frames`` frames) and the fit-error threshold for lost tracks.

    ``frames`` is any iterable of the ``F`` frames in the order of ``shapes`` (a generator
    that decodes them is fine): it is read once, and only ``batch_size`` cropped faces and a
    few hundred frames for the detector and the threshold are held at a time, so memory stays
    flat in ``F``. The appearance PCA is then built incrementally (menpofit's incremental PCA,
    the ``working_components`` leading components kept between batches; ``None``: all, which
    equals a batch PCA); the shape PCA is always built on all shapes, and the variance kept
    is measured against the total variance of all warped faces. ``batch_size=None``: one
    batch, every face in memory (menpofit's plain batch build).

    ``threads``: 1 builds in this thread alone; 2 or more decode, check and crop the frames
    in a second thread, a batch ahead of the model, and increment the appearance models in a
    third while the next batch is warped, each BLAS call on one thread. The model is the
    same, byte for byte, as with ``threads=1`` and ``OPENBLAS_NUM_THREADS=1`` (the same steps
    on the same frames, in the same order; the number of BLAS threads changes the round-off).
    """
    from menpo.feature import no_op
    from menpo.shape import PointCloud
    from menpofit.builder import compute_reference_shape
    from menpofit.modelinstance import OrthoPDM

    shapes = _check_shapes(shapes)
    n = len(shapes)
    if hasattr(frames, "__len__") and len(frames) != n:
        raise InputError(f"{len(frames)} frames but {n} shapes")
    if n < max(n_shape, n_appearance) + 2:
        raise InputError(
            f"{n} training frames cannot give {n_shape} shape and {n_appearance} appearance "
            f"components (need at least {max(n_shape, n_appearance) + 2})"
        )
    scales = tuple(float(s) for s in scales)
    if list(scales) != sorted(scales) or scales[-1] != 1.0:
        raise InputError(f"scales must be ascending and end with 1.0, got {scales}")
    if batch_size is not None and batch_size < 2:
        raise InputError(f"batch_size must be at least 2 (or None), got {batch_size}")
    if int(threads) < 1:
        raise InputError(f"threads must be at least 1, got {threads}")
    if working_components is not None and working_components < max(n_shape, n_appearance):
        raise InputError(
            f"working_components ({working_components}) must be at least n_appearance "
            f"({n_appearance})"
        )

    with _one_blas_thread(threads):
        # what the later steps need of the frames, taken as they stream past
        detector_picks = _spread_picks(n, detector_frames)
        error_picks = _spread_picks(n, 200)
        keep = set(detector_picks.tolist()) | set(error_picks.tolist())
        kept: dict[int, np.ndarray] = {}
        background = _BackgroundMean()
        size: list[tuple[int, int]] = []
        boxes = [_face_crop_box(shape) for shape in shapes]
        # the reference shape over all frames (menpofit takes the first batch's mean otherwise)
        reference = compute_reference_shape(
            [
                PointCloud((shape - low)[:, ::-1].copy())
                for shape, (low, _) in zip(shapes, boxes, strict=True)
            ],
            diagonal,
        )

        def faces():
            """The training faces, cropped so the model's images stay small, one at a time."""
            for i, frame, shape in _check_frames_shapes(frames, shapes):
                if not size:
                    size.append(frame.shape[:2])
                background.add(frame, shape)
                if i in keep:
                    kept[i] = frame.copy()
                low, high = boxes[i]
                crop = frame[low[1] : high[1] + 1, low[0] : high[0] + 1]
                yield as_menpo_image(crop, shape - low)

        with warnings.catch_warnings(), contextlib.ExitStack() as stack:
            warnings.simplefilter("ignore")
            stream, executor = faces(), None
            if threads > 1:
                from concurrent.futures import ThreadPoolExecutor

                stream = stack.enter_context(
                    contextlib.closing(_prefetched(stream, batch_size or 100))
                )
                executor = stack.enter_context(ThreadPoolExecutor(1, thread_name_prefix="aam-pca"))
            streaming = _streaming_aam_class()(
                stream,
                executor=executor,
                group="PTS",
                holistic_features=no_op,
                reference_shape=reference,
                diagonal=diagonal,
                scales=scales,
                max_shape_components=None,
                max_appearance_components=working_components,
                batch_size=batch_size,
                verbose=verbose,
            )
            aam, texture_variance = streaming.finish()
        del streaming
        shape_pca = aam.shape_models[-1].model
        app_pca = aam.appearance_models[-1]
        if shape_pca.n_components < n_shape or app_pca.n_components < n_appearance:
            raise InputError(
                f"the training frames give only {shape_pca.n_components} shape and "
                f"{app_pca.n_components} appearance components; asked for {n_shape} and "
                f"{n_appearance} (more varied frames are needed)"
            )
        variance = {
            "shape": float(shape_pca.eigenvalues[:n_shape].sum() / shape_pca.original_variance()),
            "appearance": float(app_pca.eigenvalues[:n_appearance].sum() / texture_variance[-1]),
        }
        for j, sm in enumerate(aam.shape_models):
            sm.model.trim_components(n_shape)
            aam.shape_models[j] = OrthoPDM(sm.model)  # rebuilt so its cached bases agree
        for am in aam.appearance_models:
            am.trim_components(n_appearance)
        aam.max_shape_components = [n_shape] * len(scales)
        aam.max_appearance_components = [n_appearance] * len(scales)
        height, width = size[0]
        return _finish_model(
            aam,
            shapes,
            (height, width),
            variance,
            background.mean(),
            kept,
            detector_picks,
            error_picks,
            detector,
            info={
                "n_frames": n,
                "frame_size": [int(height), int(width)],
                "scales": list(scales),
                "diagonal": diagonal,
                "n_shape": n_shape,
                "n_appearance": n_appearance,
                "batch_size": batch_size,
                "working_components": working_components,
            },
        )


def _finish_model(
    aam, shapes, size, variance, background, kept, detector_picks, error_picks, detector, info
) -> FaceModel:
    """The :class:`FaceModel` around a built (trimmed) menpofit AAM: the mean pose, the
    detector-box relation and the lost-track threshold learned from the training frames
    (``kept``: index -> frame, for the picked indices)."""
    model = FaceModel(
        **menpofit_arrays(aam),
        aam=aam,
        frame_size=(int(size[0]), int(size[1])),
        mean_pose=np.zeros(4),
        background=background,
        box_to_shape=np.array([0.0, 0.0, 1.0]),
        fail_threshold=0.5,
        variance=variance,
    )
    poses = pose_of_landmarks(model, shapes)
    model.mean_pose = poses.mean(axis=0)
    model.plate, model.plate_shape = _plate_frame(model, kept, shapes)
    model.box_to_shape, det_info = _learn_box_to_shape(
        model, kept, shapes, detector_picks, detector
    )
    model.info = {
        **info,
        "pose_scale_std": float(np.std(np.hypot(poses[:, 0], poses[:, 1]))),
        **det_info,
    }
    # fit error of the model at the true shapes sets the lost-track threshold
    errs = np.array([error_at_shape(model, kept[i], shapes[i]) for i in error_picks])
    model.info["training_fit_error_median"] = float(np.median(errs))
    model.info["training_fit_error_p99"] = float(np.percentile(errs, 99))
    model.fail_threshold = float(min(0.9, max(0.5, 3.0 * np.percentile(errs, 99))))
    return model


def _plate_frame(model: FaceModel, kept: dict, shapes) -> tuple[np.ndarray, np.ndarray]:
    """The plate: of the training frames held while the frames streamed past (``kept``: index
    -> frame, a few hundred spread evenly over all of them), the one whose shape lies nearest
    the mean shape at the mean pose (picked from the shapes alone), and its shape."""
    picks = np.array(sorted(kept))
    target = apply_similarity(model.mean_pose, model.mean_shape)
    index = int(picks[plate.plate_index(np.asarray(shapes)[picks], target)])
    return np.array(kept[index], dtype=np.uint8), np.array(shapes[index], dtype=float)


def _learn_box_to_shape(model, frames, shapes, picks, detector):
    """Mean face-box -> shape relation ``(dx, dy, size)`` in units of the box width.

    ``dx, dy``: offset of the shape's centroid from the box centre; ``size``: RMS
    radius of the shape about its centroid. Learned from detections on the training
    frames ``picks`` (``frames[i]`` for each, a mapping or a sequence) that overlap their
    annotated face.
    """
    rel = []
    for i in picks:
        box = detector(np.asarray(frames[i]))
        if box is None:
            continue
        truth = detection.box_of_shape(shapes[i])
        if detection.box_overlap(box, truth) < 0.3:
            continue
        rel.append(_shape_relative_to_box(shapes[i], box))
    info = {"detector_tried": int(len(picks)), "detector_found": len(rel)}
    if rel:
        rel = np.array(rel)
        info["detector_init_spread"] = rel.std(axis=0).round(4).tolist()
        return rel.mean(axis=0), info
    warnings.warn(
        "the face detector found no face in the training frames; initial shapes from a "
        "detector box will assume the box is the landmarks' bounding box",
        stacklevel=3,
    )
    rel = np.array([_shape_relative_to_box(s, detection.box_of_shape(s)) for s in shapes])
    return rel.mean(axis=0), info


def _shape_relative_to_box(shape: np.ndarray, box: np.ndarray) -> np.ndarray:
    x, y, w, h = box
    centre = shape.mean(axis=0)
    radius = np.sqrt(np.mean(np.sum((shape - centre) ** 2, axis=1)))
    return np.array([(centre[0] - (x + w / 2)) / w, (centre[1] - (y + h / 2)) / w, radius / w])
