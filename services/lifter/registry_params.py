"""The object registry's rules (registry.py), nested in the lifter's settings: pydantic, so each is
checked where it is set (LIFTER_REGISTRY__MIN_SUPPORT=0.3) and defined once."""

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

from services.lifter.visibility import VisibilityParams

Positive = Annotated[float, Field(gt=0)]
Count = Annotated[int, Field(ge=1)]
NonNegative = Annotated[float, Field(ge=0)]


class RegistryParams(BaseModel):
    """The registry's rules; the lifter's settings hold them (LIFTER_REGISTRY__MIN_SUPPORT=0.3, ...)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    eps_m: Positive = Field(0.3, description="DBSCAN's neighbourhood radius")
    min_samples: Count = Field(3, description="DBSCAN's core point count")
    max_points_per_label: Annotated[int, Field(ge=10)] = Field(2000, description="recent observations kept per label")
    match_radius_m: Positive = Field(0.75, description="a new cluster within this of an instance keeps its id")
    recluster_batch: Count = Field(3, description="re-cluster a label once this many new observations wait ...")
    recluster_share: Annotated[float, Field(ge=0)] = Field(
        0.04, description="... and this share of its history (bounds the cost: a crowded room's 16 chairs a frame)"
    )
    min_views: Count = Field(2, description="camera positions (cells of view_cell_m) an object must be seen from")
    view_cell_m: Positive = 0.25
    min_looks: Annotated[int, Field(ge=0)] = Field(4, description="frames that should have shown it, to be judged")
    min_support: Annotated[float, Field(ge=0, le=1)] = Field(0.4, description="its detection ratio over those frames")
    support_window: Count = Field(50, description="the support follows the last this many looks")
    missing_looks: Count = Field(8, description="frames in a row showing an object's place without it: missing ...")
    missing_after_s: NonNegative = Field(1.0, description="... over at least this long")
    empty_looks: Count = Field(3, description="... or this many of them whose fused depth passes through its place")
    remove_after_s: NonNegative = Field(5.0, description="missing this long (and missed as often again): removed")
    moved_unseen_m: NonNegative = Field(
        2.0, description="one of its label first seen this near a missing object, where no frame kept had looked "
        "before, is it, moved (0: only where frames had seen through the place)",
    )  # fmt: skip
    recent_views: Count = Field(300, description="past frames kept (downsampled) to weigh a new cluster at once")
    recent_view_width_px: Count = 80
    visibility: VisibilityParams = VisibilityParams()
