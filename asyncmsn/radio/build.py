"""Radio models from their config: ``radio.loss`` to a loss model, ``radio.mac`` to a MAC."""

from __future__ import annotations

import numpy as np

from asyncmsn.config.radio_models import (
    AlohaConfig,
    CsmaConfig,
    GilbertElliottLossConfig,
    IndependentLossConfig,
    LossModelConfig,
    MacSetting,
    ShadowingLossConfig,
    WallLossConfig,
)
from asyncmsn.radio.loss import (
    CompositeLoss,
    GilbertElliott,
    IndependentLoss,
    LogDistanceShadowing,
    LossModel,
    Walls,
    WallShadowing,
)
from asyncmsn.radio.mac import Aloha, Csma, path_loss_power


def loss_model(
    setting: float | LossModelConfig | list[LossModelConfig], world: Walls | None = None
) -> LossModel:
    """The loss model ``radio.loss`` describes; a list composes its members in order.

    Args:
        setting: The ``radio.loss`` setting.
        world: The walls ``walls`` loss models look through (``asyncmsn.world.World``).

    Raises:
        ValueError: A ``walls`` model without a world.
    """
    if isinstance(setting, list):
        return CompositeLoss(*(loss_model(item, world) for item in setting))
    if isinstance(setting, WallLossConfig):
        if world is None:
            raise ValueError("a 'walls' loss model needs a world")
        return WallShadowing(world, setting.penetration)
    if isinstance(setting, ShadowingLossConfig):
        return LogDistanceShadowing(**setting.model_dump(exclude={"kind"}))
    if isinstance(setting, GilbertElliottLossConfig):
        return GilbertElliott(**setting.model_dump(exclude={"kind"}))
    if isinstance(setting, IndependentLossConfig):
        return IndependentLoss(setting.p)
    return IndependentLoss(setting)


def shadowing_of(loss: LossModel) -> LogDistanceShadowing | None:
    """The shadowing model inside ``loss`` (itself or a component), if any."""
    if isinstance(loss, LogDistanceShadowing):
        return loss
    if isinstance(loss, CompositeLoss):
        return loss.find(LogDistanceShadowing)
    return None


def mac_model(setting: MacSetting, loss: LossModel, rng: np.random.Generator) -> Aloha | None:
    """The MAC ``radio.mac`` describes, ``None`` for ``none``.

    Args:
        setting: The ``radio.mac`` section.
        loss: The channel's loss model; capture uses its shadowing model's mean received
            power when there is one, else d^−η with ``path_loss_exponent``.
        rng: Stream of the CSMA backoff draws (unused by the other MACs).
    """
    if not isinstance(setting, AlohaConfig | CsmaConfig):
        return None
    shadowing = shadowing_of(loss)
    shared = dict(
        packet_bytes=setting.packet_bytes,
        bitrate=setting.bitrate,
        capture_threshold_db=setting.capture_threshold_db,
        propagation=setting.propagation,
        rx_power_dbm=(
            shadowing.mean_rx_power_dbm
            if shadowing is not None
            else path_loss_power(setting.path_loss_exponent)
        ),
    )
    if isinstance(setting, AlohaConfig):
        return Aloha(**shared)
    return Csma(
        rng,
        slot=setting.slot,
        min_exponent=setting.min_exponent,
        max_exponent=setting.max_exponent,
        max_backoffs=setting.max_backoffs,
        turnaround=setting.turnaround,
        **shared,
    )
