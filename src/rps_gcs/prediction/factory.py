"""The one place a predictor is chosen by name (``predictor.kind``)."""

from __future__ import annotations

from typing import cast

from rps_gcs.prediction.implicit import ImplicitPredictor
from rps_gcs.prediction.linear_model import LinearModel
from rps_gcs.prediction.predictor import Predictor, PredictorKind
from rps_gcs.prediction.smith import SmithPredictor


def make_predictor(kind: str, model: LinearModel, horizon_s: float, uplink_s: float):
    """``horizon_s``: the assumed uplink + downlink (+ vehicle dead time); ``uplink_s``: its
    uplink part (+ vehicle dead time)."""
    if kind in ("smith", "filtered_smith"):
        return SmithPredictor(model, horizon_s, uplink_s, filtered=kind == "filtered_smith")
    if kind == "paper_implicit":
        return ImplicitPredictor(model, horizon_s, uplink_s)
    return Predictor(cast(PredictorKind, kind), model, horizon_s, uplink_s)  # Predictor checks the name
