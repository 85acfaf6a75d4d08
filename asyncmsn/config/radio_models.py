"""Pydantic models of the radio's loss and MAC settings (``radio.loss``, ``radio.mac``).

``radio.loss`` is a number (independent drop probability, as before), one mapping
``{kind: independent | shadowing | gilbert_elliott | walls, ...}``, or a list of such mappings,
composed (a copy survives only if every component keeps it). ``radio.mac`` is
``{kind: none | aloha | csma, ...}`` or just the kind's name. Units and defaults of every field
are in its docstring; ``asyncmsn.radio.build`` turns these settings into models.
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from typing import Annotated, Any, Literal

from pydantic import (
    BeforeValidator,
    Field,
    Tag,
    ValidationError,
    WrapValidator,
    model_validator,
)
from pydantic_core import InitErrorDetails, PydanticCustomError

from asyncmsn.config.base import FieldError, Strict, StrictAdapter, kind_or

# --- loss -------------------------------------------------------------------------------


class IndependentLossConfig(Strict):
    """Each copy in range is dropped independently with probability ``p``."""

    kind: Literal["independent"] = "independent"
    """Selects this variant (``independent``). Default ``independent`` when omitted."""
    p: float = Field(0.0, ge=0, le=1)
    """Drop probability per copy (dimensionless). Default 0."""


class ShadowingLossConfig(Strict):
    """Log-distance path loss with log-normal shadowing; received iff above sensitivity.

    PRR(d) = Q((sensitivity − P̄(d)) / σ), P̄(d) = P_t − PL(d0) − 10 η log10(d / d0). The
    defaults give PRR 0.5 at 100 m and the transitional region (0.95 to 0.05) from 68 m to
    146 m.
    """

    kind: Literal["shadowing"] = "shadowing"
    """Selects this variant (``shadowing``); required to choose it. Default ``shadowing``."""
    tx_power_dbm: float = 0.0
    """Transmit power P_t in dBm. Default 0."""
    reference_loss_db: float = 40.0
    """Path loss PL(d0) at the reference distance in dB. Default 40 (free space, 1 m,
    2.4 GHz)."""
    reference_distance: float = Field(1.0, gt=0)
    """Reference distance d0 in metres; closer receivers get PL(d0). Default 1."""
    exponent: float = Field(3.0, gt=0)
    """Path-loss exponent η (dimensionless; 2 in free space). Default 3."""
    sigma_db: float = Field(3.0, ge=0)
    """Standard deviation σ of the shadowing in dB, drawn per copy (0: a sharp disc).
    Default 3."""
    sensitivity_dbm: float = -100.0
    """Receiver sensitivity in dBm: a copy is received iff its power is at least this.
    Default −100."""


class GilbertElliottLossConfig(Strict):
    """Burst loss: a good/bad Markov chain per directed link, one step per copy offered."""

    kind: Literal["gilbert_elliott"] = "gilbert_elliott"
    """Selects this variant (``gilbert_elliott``); required to choose it.
    Default ``gilbert_elliott``."""
    p: float = Field(0.05, ge=0, le=1)
    """Probability per copy of going from good to bad (dimensionless). Default 0.05."""
    r: float = Field(0.5, gt=0, le=1)
    """Probability per copy of going from bad to good (dimensionless); the mean bad burst is
    1/r copies. Default 0.5."""
    loss_good: float = Field(0.0, ge=0, le=1)
    """Loss probability e_g in the good state (dimensionless). Default 0."""
    loss_bad: float = Field(1.0, ge=0, le=1)
    """Loss probability e_b in the bad state (dimensionless). Default 1."""


class WallLossConfig(Strict):
    """Obstacles stop radio: each wall crossed on the straight path passes a copy or not.

    A copy survives with probability ``penetration ** walls``, ``walls`` the number of walls
    of ``world`` crossed between sender and receiver (a polygon or a disc in the way counts
    two). Needs a ``world``.
    """

    kind: Literal["walls"] = "walls"
    """Selects this variant (``walls``); required to choose it. Default ``walls``."""
    penetration: float = Field(0.0, ge=0, le=1)
    """Probability that a copy passes one wall (dimensionless). Default 0 (walls stop
    radio)."""


LossModelConfig = (
    IndependentLossConfig | ShadowingLossConfig | GilbertElliottLossConfig | WallLossConfig
)
_MODELS = {
    "independent": IndependentLossConfig,
    "shadowing": ShadowingLossConfig,
    "gilbert_elliott": GilbertElliottLossConfig,
    "walls": WallLossConfig,
}
_LOSS_KINDS = tuple(_MODELS)
_one_loss = StrictAdapter(
    Annotated[
        Annotated[IndependentLossConfig, Tag("independent")]
        | Annotated[ShadowingLossConfig, Tag("shadowing")]
        | Annotated[GilbertElliottLossConfig, Tag("gilbert_elliott")]
        | Annotated[WallLossConfig, Tag("walls")],
        kind_or("independent"),
    ]
)
_probability = StrictAdapter(Annotated[float, Field(ge=0, le=1)])


def _validate_loss(value: Any, handler) -> Any:
    # Dispatching by type here, rather than in a pydantic union, reports each mistake once at
    # its own key (``radio.loss``, ``radio.loss.sigma_db``, ``radio.loss.1.kind``) instead of
    # once per union member.
    if isinstance(value, list):
        errors: list[InitErrorDetails] = []
        specs = []
        for i, item in enumerate(value):
            try:
                specs.append(_one_spec(item))
            except _SpecError as exc:
                errors.extend({**detail, "loc": (i, *detail["loc"])} for detail in exc.details)
        if errors:
            raise ValidationError.from_exception_data("loss", errors)
        return specs
    if isinstance(value, dict):
        try:
            return _one_spec(value)
        except _SpecError as exc:
            raise ValidationError.from_exception_data("loss", exc.details) from None
    return _probability.validate_python(value)


class _SpecError(Exception):
    def __init__(self, details: list[InitErrorDetails]):
        self.details = details


def _one_spec(value: Any) -> LossModelConfig:
    """One loss model from a mapping (or, inside a list, a number: independent loss)."""
    if not isinstance(value, dict):
        try:
            return IndependentLossConfig(p=_probability.validate_python(value))
        except ValidationError as exc:
            raise _SpecError(_details(exc)) from None
    kind = value.get("kind", "independent")
    if kind not in _LOSS_KINDS:
        expected = ", ".join(repr(k) for k in _LOSS_KINDS)
        message = f"unknown kind {kind!r}; expected one of {expected}" + _hint(kind, _LOSS_KINDS)
        error = PydanticCustomError("loss_kind", message)
        raise _SpecError([InitErrorDetails(type=error, loc=("kind",), input=value)])
    try:
        return _one_loss.validate_python(value)
    except ValidationError as exc:
        raise _SpecError(_details(exc, list(_MODELS[kind].model_fields))) from None


def _hint(word: Any, candidates: Sequence[str]) -> str:
    close = difflib.get_close_matches(str(word), candidates, n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def _details(exc: ValidationError, fields: Sequence[str] = ()) -> list[InitErrorDetails]:
    """The errors of ``exc``, without pydantic's union tag in their keys.

    Unknown keys get their did-you-mean from the chosen model's ``fields`` here: inside a list
    the loader cannot tell which model an item is.
    """
    details = []
    for err in exc.errors():
        loc = tuple(err["loc"])
        if loc and loc[0] in _LOSS_KINDS:
            loc = loc[1:]
        if err["type"] == "extra_forbidden" and loc:
            message = f"unknown key {loc[-1]!r}" + _hint(loc[-1], fields)
            error = PydanticCustomError("unknown_key", message)
            # A mapping as input keeps the loader from appending "(got ...)".
            details.append(InitErrorDetails(type=error, loc=loc, input={}))
            continue
        detail = InitErrorDetails(type=err["type"], loc=loc, input=err["input"])
        if "ctx" in err:
            detail["ctx"] = err["ctx"]
        details.append(detail)
    return details


LossSetting = Annotated[
    float
    | IndependentLossConfig
    | ShadowingLossConfig
    | GilbertElliottLossConfig
    | WallLossConfig
    # The list's members are listed above too, so the loader finds their fields and kinds.
    | list[IndependentLossConfig | ShadowingLossConfig | GilbertElliottLossConfig | WallLossConfig],
    WrapValidator(_validate_loss),
]
"""Type of ``radio.loss``: a probability, one loss model, or a list of them."""


# --- MAC --------------------------------------------------------------------------------


class NoMacConfig(Strict):
    """No shared medium: copies never interfere and beacons go out at once."""

    kind: Literal["none"] = "none"
    """Selects this variant (``none``). Default ``none`` when omitted in its section."""


class LogDistancePathLossConfig(Strict):
    """Log-distance path loss P(d) = P_t − PL(d0) − 10 η log10(d / d0) (ns-3's defaults)."""

    kind: Literal["log_distance"] = "log_distance"
    """Selects this variant (``log_distance``). Default ``log_distance`` when omitted."""
    tx_power_dbm: float = Field(0.0, allow_inf_nan=False)
    """Transmit power P_t in dBm. Default 0."""
    reference_loss_db: float = Field(46.6777, allow_inf_nan=False)
    """Path loss PL(d0) at the reference distance in dB. Default 46.6777 (ns-3)."""
    reference_distance: float = Field(1.0, gt=0, allow_inf_nan=False)
    """Reference distance d0 in metres; closer receivers get PL(d0). Default 1."""
    exponent: float = Field(3.0, gt=0, allow_inf_nan=False)
    """Path-loss exponent η (dimensionless). Default 3."""


class FixedRssConfig(Strict):
    """Every copy arrives at one received power (ns-3's FixedRssLossModel)."""

    kind: Literal["fixed_rss"] = "fixed_rss"
    """Selects this variant (``fixed_rss``); required to choose it. Default ``fixed_rss``."""
    rss_dbm: float = Field(-80.0, allow_inf_nan=False)
    """Received power in dBm. Default −80."""


PathLossSetting = Annotated[
    Annotated[LogDistancePathLossConfig, Tag("log_distance")]
    | Annotated[FixedRssConfig, Tag("fixed_rss")],
    kind_or("log_distance"),
]
"""Type of ``radio.mac.path_loss``: ``{kind: log_distance | fixed_rss, ...}``."""


class SharedMediumConfig(Strict):
    """Settings common to every MAC on a shared medium.

    ``reception`` chooses what an overlap does (``asyncmsn.radio.reception`` for ``sinr``,
    ``asyncmsn.radio.mac`` for ``collision``); the keys after it set the SINR model.
    """

    packet_bytes: int = Field(32, ge=1)
    """Bytes on the air per beacon, headers included. Default 32 (1.024 ms at 250 kbit/s)."""
    bitrate: float = Field(250_000.0, gt=0, allow_inf_nan=False)
    """Radio bit rate in bit/s. Default 250000 (IEEE 802.15.4 at 2.4 GHz)."""
    capture_threshold_db: float | None = None
    """Signal-to-interference ratio in dB at which a copy survives an overlap; null for no
    capture (every overlap loses both copies). Default null."""
    path_loss_exponent: float = Field(3.0, gt=0)
    """Exponent η of the d^−η received power used for capture when no shadowing loss model
    gives the mean received power (dimensionless). Default 3."""
    propagation: bool = False
    """Add the propagation delay distance / speed of light to every copy. Default false."""
    reception: Literal["sinr", "collision"] | None = None
    """``sinr``: per-receiver preamble lock and the 802.15.4 O-QPSK error model at the SINR;
    ``collision``: every overlap loses both copies (or capture by ``capture_threshold_db``).
    Default null: ``collision`` when ``capture_threshold_db`` is set, else ``sinr``."""
    path_loss: PathLossSetting = Field(default_factory=LogDistancePathLossConfig)
    """Received power of a copy under ``sinr`` (with a ``shadowing`` loss model, that model's
    mean power and per-copy draw are used instead). Default log-distance, ns-3's defaults."""
    noise_floor_dbm: float = Field(-106.99, allow_inf_nan=False)
    """Noise power under ``sinr`` in dBm. Default −106.99 (k·290 K over 5 MHz, as ns-3)."""
    lock_threshold_db: float = Field(-5.0, allow_inf_nan=False)
    """SINR in dB a copy must exceed at its start to lock an idle receiver. Default −5."""
    cca_threshold_dbm: float | None = Field(-96.58, allow_inf_nan=False)
    """Energy on the air in dBm at which CSMA senses busy under ``sinr``; null: any copy on
    the air. Default −96.58 (ns-3: sensitivity −106.58 dBm + 10 dB)."""
    rx_turnaround: float = Field(192e-6, ge=0, allow_inf_nan=False)
    """Seconds after its own transmission during which a robot cannot lock onto a copy under
    ``sinr`` (TX-to-RX turnaround). Default 192e-6 (12 symbols)."""

    @property
    def reception_kind(self) -> str:
        """The reception model in force: ``reception``, or its default."""
        if self.reception is not None:
            return self.reception
        return "collision" if self.capture_threshold_db is not None else "sinr"

    @model_validator(mode="after")
    def _capture_needs_collision(self):
        if self.reception == "sinr" and self.capture_threshold_db is not None:
            raise FieldError(("capture_threshold_db",), "needs reception: collision")
        return self


class AlohaConfig(SharedMediumConfig):
    """Pure ALOHA: every beacon goes on the air the moment it is created."""

    kind: Literal["aloha"] = "aloha"
    """Selects this variant (``aloha``); required to choose it. Default ``aloha``."""


class CsmaConfig(SharedMediumConfig):
    """Unslotted CSMA-CA with binary exponential backoff (IEEE 802.15.4 style)."""

    kind: Literal["csma"] = "csma"
    """Selects this variant (``csma``); required to choose it. Default ``csma``."""
    slot: float = Field(320e-6, gt=0)
    """Unit backoff period in seconds. Default 320e-6 (20 symbols of 16 µs)."""
    min_exponent: int = Field(3, ge=0, le=20)
    """Initial backoff exponent BE: the first wait is uniform in [0, 2^BE − 1] slots; 0 senses
    at once (dimensionless). Default 3."""
    max_exponent: int = Field(5, ge=0, le=20)
    """Largest backoff exponent, >= min_exponent (dimensionless). Default 5."""
    max_backoffs: int = Field(4, ge=0)
    """Busy assessments tolerated; one more drops the beacon (dimensionless). Default 4."""
    turnaround: float = Field(192e-6, ge=0)
    """Seconds from an idle assessment to the start of transmission (RX-to-TX turnaround).
    Default 192e-6 (12 symbols)."""

    @model_validator(mode="after")
    def _exponents_ordered(self):
        if self.max_exponent < self.min_exponent:
            raise ValueError("max_exponent must be >= min_exponent")
        return self


def _name_is_kind(value: Any) -> Any:
    return {"kind": value} if isinstance(value, str) else value


MacSetting = Annotated[
    Annotated[NoMacConfig, Tag("none")]
    | Annotated[AlohaConfig, Tag("aloha")]
    | Annotated[CsmaConfig, Tag("csma")],
    kind_or("none"),
    BeforeValidator(_name_is_kind),
]
"""Type of ``radio.mac``: ``{kind: none | aloha | csma, ...}`` or the kind's name alone."""
