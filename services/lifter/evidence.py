"""The registry's evidence rules for a detector: those its model asks for (Detections.evidence,
from the model's metadata), except the ones the operator set (LIFTER_REGISTRY__MIN_SUPPORT, ...), which
stand; the lifter's own for a detector that asks none (the sim sensor they were measured on, a
user's YOLO export)."""

from liftnav.messages import EvidenceRules
from services.lifter.registry_params import RegistryParams


def registry_params_for(own: RegistryParams, rules: EvidenceRules | None, set_by_operator: set[str]) -> RegistryParams:
    """own with the model's rules in place, but for the names in set_by_operator."""
    asked = {} if rules is None else rules.model_dump()
    return own.model_copy(update={name: value for name, value in asked.items() if name not in set_by_operator})


def rules_in_force(params: RegistryParams) -> EvidenceRules:
    """The evidence rules a registry's parameters hold."""
    return EvidenceRules(min_support=params.min_support, min_looks=params.min_looks, min_views=params.min_views)


def describe(params: RegistryParams, rules: EvidenceRules | None, set_by_operator: set[str]) -> str:
    kept = sorted(set(EvidenceRules.model_fields) & set_by_operator) if rules is not None else []
    source = "the lifter's own settings" if rules is None else "the model's metadata"
    if kept:
        source += f"; LIFTER_REGISTRY__* settings keep {', '.join(kept)}"
    return f"{rules_in_force(params).describe()} ({source})"
