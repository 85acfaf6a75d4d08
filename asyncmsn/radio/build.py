"""Radio models from their config: ``radio.loss`` to a loss model, ``radio.mac`` to a MAC."""

from __future__ import annotations

import numpy as np

from asyncmsn.config.radio_models import (
    AlohaConfig,
    CsmaConfig,
    FixedRssConfig,
    GilbertElliottLossConfig,
    IndependentLossConfig,
    LogDistancePathLossConfig,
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
from asyncmsn.radio.propagation import FixedRss, LogDistance, Propagation
from asyncmsn.radio.reception import SinrReception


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


def path_loss_model(setting: LogDistancePathLossConfig | FixedRssConfig) -> Propagation:
    """The received-power model ``radio.mac.path_loss`` describes."""
    if isinstance(setting, FixedRssConfig):
        return FixedRss(setting.rss_dbm)
    return LogDistance(**setting.model_dump(exclude={"kind"}))


class MeanShadowingPower:
    """A shadowing loss model's mean received power as a propagation model."""

    def __init__(self, shadowing: LogDistanceShadowing):
        self.shadowing = shadowing

    def rx_power_dbm(self, d: np.ndarray) -> np.ndarray:
        """Mean power P̄(d) in dBm at distances ``d`` in metres."""
        return self.shadowing.mean_rx_power_dbm(d)


def reception_model(
    setting: AlohaConfig | CsmaConfig, loss: LossModel, rng: np.random.Generator | None
) -> SinrReception | None:
    """The SINR reception of ``radio.mac``, ``None`` under ``reception: collision``.

    Args:
        setting: The ``radio.mac`` section.
        loss: The channel's loss model. When it is a shadowing model, its per-copy draw gives
            both the copy's existence and its power; a shadowing model among others (whose
            draws merge into one) gives its mean power, the shadowing then deciding only
            which copies exist. Otherwise ``radio.mac.path_loss`` gives the power.
        rng: Stream of the error-model draws. Default: a stream of seed 0 (tests).
    """
    if setting.reception_kind != "sinr":
        return None
    shadowing = loss if isinstance(loss, LogDistanceShadowing) else None
    inside = shadowing_of(loss)
    path_loss = path_loss_model(setting.path_loss)
    if shadowing is None and inside is not None:
        path_loss = MeanShadowingPower(inside)
    return SinrReception(
        rng if rng is not None else np.random.default_rng(0),
        path_loss=path_loss,
        shadowing=shadowing,
        bitrate=setting.bitrate,
        noise_floor_dbm=setting.noise_floor_dbm,
        lock_threshold_db=setting.lock_threshold_db,
        cca_threshold_dbm=setting.cca_threshold_dbm,
        rx_turnaround=setting.rx_turnaround,
    )


def mac_model(
    setting: MacSetting,
    loss: LossModel,
    rng: np.random.Generator,
    reception_rng: np.random.Generator | None = None,
) -> Aloha | None:
    """The MAC ``radio.mac`` describes, ``None`` for ``none``.

    Args:
        setting: The ``radio.mac`` section.
        loss: The channel's loss model; capture uses its shadowing model's mean received
            power when there is one, else d^−η with ``path_loss_exponent``.
        rng: Stream of the CSMA backoff draws (unused by the other MACs).
        reception_rng: Stream of the SINR error-model draws. Default: seed 0.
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
        reception=reception_model(setting, loss, reception_rng),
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
