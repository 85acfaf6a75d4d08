"""Pydantic model of ``radio.ns3``: the ns-3 radio backend (``radio.backend: ns3``).

Read only when ``radio.backend`` is ``ns3`` (``pip install -e '.[ns3]'``); the backend itself
is ``asyncmsn.radio.ns3``. Every robot is an ns-3 node with one device (IEEE 802.15.4 or
802.11g ad hoc) on one channel. Units and defaults are in each field's
docstring.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from asyncmsn.config.base import FieldError, Strict
from asyncmsn.config.radio_models import LogDistancePathLossConfig, PathLossSetting


class Ns3Config(Strict):
    """The ns-3 devices, channel and MAC every robot's node gets."""

    device: Literal["lrwpan", "wifi_adhoc"] = "lrwpan"
    """The ns-3 device: ``lrwpan`` (IEEE 802.15.4 O-QPSK at 2.4 GHz, 250 kbit/s, 0 dBm, ns-3's
    ``LrWpanNetDevice``) or ``wifi_adhoc`` (IEEE 802.11g ad hoc, ``AdhocWifiMac`` on a
    ``YansWifiChannel``: ERP-OFDM at 2.4 GHz, 20 MHz, broadcasts at 6 Mbit/s through a
    ``ConstantRateWifiManager``, ns-3's default 16.02 dBm, noise figure 7 dB, preamble
    detection at 4 dB SNR and −82 dBm; channel access is the 802.11 DCF, so ``mac`` must be
    ``csma``). Default ``lrwpan``."""
    mac: Literal["csma", "aloha"] = "aloha"
    """Channel access under ``lrwpan``: ``csma`` (the LR-WPAN MAC's unslotted CSMA-CA,
    broadcast without acknowledgement) or ``aloha`` (the MAC bypassed: each beacon goes on the
    air at its own instant). Default ``aloha``; ``wifi_adhoc`` needs ``csma`` (its DCF)."""
    payload_bytes: int = Field(15, ge=1, le=100)
    """Beacon payload in bytes. ``lrwpan`` adds the MAC header (9 bytes, short addresses, PAN
    ID compression), the FCS (2 bytes) and the 6-byte SHR and PHR: the default is a 32-byte
    frame, 1.024 ms. ``wifi_adhoc`` adds a 24-byte MAC header, 8-byte LLC/SNAP and 4-byte
    FCS: 51 bytes, 98 µs at 6 Mbit/s. A neighbour list carried under mutual consistency adds
    its bytes. Default 15."""
    path_loss: PathLossSetting = Field(default_factory=LogDistancePathLossConfig)
    """The channel's loss model: ``{kind: log_distance, exponent, reference_loss_db,
    reference_distance}`` (ns-3's ``LogDistancePropagationLossModel``; defaults 3,
    46.6777 dB, 1 m) or ``{kind: fixed_rss, rss_dbm}`` (``FixedRssLossModel``). Devices
    transmit at ns-3's default powers (above), so ``path_loss.tx_power_dbm`` must be 0.
    Default log-distance."""

    min_exponent: int = Field(3, ge=0, le=8)
    """CSMA-CA macMinBE under ``lrwpan`` (dimensionless). Default 3."""
    max_exponent: int = Field(5, ge=3, le=8)
    """CSMA-CA macMaxBE under ``lrwpan`` (dimensionless). Default 5."""
    max_backoffs: int = Field(4, ge=0, le=5)
    """CSMA-CA macMaxCSMABackoffs under ``lrwpan``: busy assessments before a beacon is
    dropped (dimensionless). Default 4."""

    @model_validator(mode="after")
    def _ns3_transmits_at_0_dbm(self):
        if getattr(self.path_loss, "tx_power_dbm", 0.0) != 0.0:
            raise FieldError(
                ("path_loss", "tx_power_dbm"), "must be 0: the devices send at ns-3's default power"
            )
        if self.device == "wifi_adhoc" and self.mac != "csma":
            raise FieldError(("mac",), "must be csma under device wifi_adhoc (802.11's DCF)")
        if self.min_exponent > self.max_exponent:
            raise FieldError(("min_exponent",), "must not exceed max_exponent")
        return self
