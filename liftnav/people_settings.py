"""The settings every service that keeps people out of what it builds shares (the mapper's TSDF,
the splatter's Gaussians): which detected classes are people, and how long a frame waits for its
detections. Pydantic only, a mixin of each service's settings (MAPPER_PEOPLE_LABELS, ...)."""

from typing import Annotated

from pydantic import BaseModel, Field


class PeopleSettings(BaseModel):
    people_labels: list[str] = Field(
        ["person"], description="detected classes kept out of what the service builds; empty: every pixel is used"
    )
    people_wait_ms: Annotated[float, Field(ge=0, le=5000)] = Field(
        1000.0, description="how long a frame waits for its detections before it is used without them"
    )
