"""The active appearance model that turns face images into facial codes and back (paper 3.2).

The paper describes each video frame by an AAM code: 8 shape parameters ``p`` and
8 appearance parameters ``lambda`` of a model built with Menpo on annotated frames
of the speaker (98.0 % of the shape and 79.9 % of the appearance variance kept),
fitted with Lucas-Kanade; the first frame of a video starts from a face detector,
every later frame from the previous frame's fit. This package builds that model
and encodes and decodes frames.

Choices, with the reasons:

- **Holistic, not patch-based.** The model is menpofit's :class:`HolisticAAM`. Its
  appearance is the whole face texture in a shape-free reference frame, so a
  code decodes to a complete face image, which is what the talking-head synthesis
  has to show. A ``PatchAAM`` only models patches around the landmarks
  (``instance()`` returns a shape and a stack of patches), which cannot be
  rendered as a face.
- **Colour appearance.** Appearance vectors hold the three RGB channels, because
  the synthesised video is in colour; a grey model would lose the colour of lips,
  skin and teeth. (No feature transform: ``holistic_features=no_op``.)
- **Codes.** ``code = [p / sqrt(eig_shape), lambda / sqrt(eig_app)]``: the 8 shape
  weights with the pose (the 4 similarity parameters: scale, rotation,
  translation) removed, then the 8 appearance weights, both in units of the
  standard deviation of their principal component (the convention of menpofit's
  ``aam.instance``). Pose is removed by a least-squares similarity
  (Procrustes) alignment of the frame's shape onto the model's mean shape.
  Appearance weights are the raw projection of the warped face (pixel values in
  [0, 1], not normalised for gain), so brightness changes show up in the code and
  come back in the decoded face.
- **Fitting.** The model is built with menpofit, but frames are fitted by our own
  numpy implementation of project-out inverse-compositional Lucas-Kanade
  (Matthews & Baker 2004) over the same two scales, with precomputed steepest
  descent images, the appearance basis plus mean and per-channel offsets
  projected out (robust to gain and bias), and the warp composed by the
  vertex-averaged affine rule. For a wider basin the first iterations at the
  coarse scale move the pose only and the coarse scale keeps shape weights within
  3 standard deviations; each scale ends at the visited shape the model explains
  best. After convergence the appearance is solved by projection. menpofit's
  stock Wiberg fitter reaches a similar accuracy but is more than ten times too
  slow for 60 fps video (``benchmarks/bench_aam.py`` compares them on the same
  frames); :func:`stock_fitter` gives it for comparison.
- **Lost tracks.** A fit is rejected when its fit error (the share of the warped
  face the model cannot explain, see :class:`FitResult`) exceeds a threshold
  learned at build time (3 x the 99th percentile on the training frames, within
  [0.5, 0.9]), a landmark leaves the frame or a shape weight is implausible.
- **Decoding** draws the decoded face (the reference-frame texture warped piecewise
  affinely onto the decoded shape, :mod:`talkinghead.warp`), placed with the mean pose of
  the training frames or given poses, into the whole frame: by default onto the *plate*,
  the training frame nearest the mean shape and pose, warped along with the face by anchor
  points outside the 68 and blended with a feathered, colour-matched edge
  (:mod:`talkinghead.plate`); ``renderer="mask"`` pastes the face on the mean background
  of the training frames instead (the earlier decoder, kept for comparison).

A shape is a ``(68, 2)`` array of ``(x, y)`` 0-based pixels (as in
:mod:`talkinghead.landmarks`); menpo's point clouds are ``(y, x)``, converted at the
boundary. Frames are RGB ``uint8`` ``(H, W, 3)``.

Modules, each importing only those above it (as menpofit splits its AAM):

- :mod:`~talkinghead.aam.geometry`: similarities of point sets, the Delaunay mesh;
- :mod:`~talkinghead.aam.model`: :class:`FaceModel`, its file format
  (:func:`save_model`, :func:`load_model`), its reference texture and shape projections;
- :mod:`~talkinghead.aam.fitter`: the fitter's precomputed levels, :func:`fit_frame`,
  :class:`FitResult`, menpofit's stock fitter;
- :mod:`~talkinghead.aam.build` (:func:`build_aam`) and :mod:`~talkinghead.aam.encoding`
  (:func:`encode_clip`, :func:`codes_from_landmarks`);
- :mod:`~talkinghead.aam.decoding` (:func:`decode`, :func:`iter_decode`; on the model only);
- :mod:`~talkinghead.aam.figures` (:func:`plot_modes`) and :mod:`~talkinghead.aam.accuracy`
  (:func:`failure_table`, :func:`landmark_errors`, :func:`fit_accuracy`,
  :func:`reconstruction_rmse`, :func:`aam_accuracy_table`).
"""

from __future__ import annotations

from talkinghead.aam.accuracy import (
    aam_accuracy_table,
    failure_table,
    fit_accuracy,
    landmark_errors,
    reconstruction_rmse,
)
from talkinghead.aam.build import build_aam
from talkinghead.aam.decoding import (
    FEATHER,
    PIXEL_FORMATS,
    RENDERERS,
    decode,
    decode_landmarks,
    iter_decode,
)
from talkinghead.aam.encoding import (
    codes_from_landmarks,
    encode_clip,
    shape_code_from_landmarks,
)
from talkinghead.aam.figures import plot_modes
from talkinghead.aam.fitter import (
    FitResult,
    fit_frame,
    fit_frame_stock,
    fitter_levels,
    sample_texture,
    stock_fitter,
)
from talkinghead.aam.geometry import (
    apply_similarity,
    delaunay,
    face_hull_mask,
    invert_similarity,
    similarity_align,
)
from talkinghead.aam.model import (
    DEFAULTS,
    FORMAT_NAME,
    FORMAT_VERSION,
    FaceModel,
    load_model,
    menpofit_arrays,
    pose_of_landmarks,
    save_model,
    shape_from_box,
)

__all__ = [
    "DEFAULTS",
    "FEATHER",
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "PIXEL_FORMATS",
    "RENDERERS",
    "FaceModel",
    "FitResult",
    "aam_accuracy_table",
    "apply_similarity",
    "build_aam",
    "codes_from_landmarks",
    "decode",
    "decode_landmarks",
    "delaunay",
    "encode_clip",
    "face_hull_mask",
    "failure_table",
    "fit_accuracy",
    "fit_frame",
    "fit_frame_stock",
    "fitter_levels",
    "invert_similarity",
    "iter_decode",
    "landmark_errors",
    "load_model",
    "menpofit_arrays",
    "plot_modes",
    "pose_of_landmarks",
    "reconstruction_rmse",
    "sample_texture",
    "save_model",
    "shape_code_from_landmarks",
    "shape_from_box",
    "similarity_align",
    "stock_fitter",
]
