"""One replication of a scenario in ns-3.44's LR-WPAN module (``pip install -e '.[ns3]'``).

The driver is a small C++ function compiled once per process through cppyy
(``asyncmsn.radio.ns3.loader``: ``from ns import ns`` loads ns-3 and its headers; it takes about
20 s and prints harmless "Failed to materialize symbols" lines); it builds devices and sends
frames through the package's helpers (``asyncmsn.radio.ns3.lrwpan``), as the ns-3 backend
does. Per scenario it creates the nodes at the given positions, one
``SingleModelSpectrumChannel`` with ``FixedRssLossModel`` or ``LogDistancePropagationLossModel``
(ns-3's defaults: exponent 3, 46.6777 dB at 1 m) and a constant-speed propagation delay, and
an ``LrWpanNetDevice`` per node (0 dBm, channel 11, default sensitivity −106.58 dBm, RX on
when idle). Beacons are 32 bytes on the air: a 26-byte PSDU (15-byte payload, 9-byte MAC
header with short addresses and PAN ID compression, 2-byte FCS) after the 6-byte SHR and
PHR, 1.024 ms at 250 kbit/s.

* ``csma``: ``McpsDataRequest`` to the broadcast address without acknowledgement, the
  MAC's unslotted CSMA-CA with BE 3..5 and 4 backoffs. Busy assessments are counted by a
  wrapper around the PHY's CCA confirm that forwards to the CSMA-CA; access failures and
  transmissions by the MCPS-DATA.confirm status; deliveries by MCPS-DATA.indication.
* ``aloha``: the MAC is bypassed on transmit (forcing the CCA idle crashes 3.44): the PHY
  is forced off (a reception in progress is cancelled) and on to TX_ON at once, the PSDU
  handed to ``PdDataRequest`` and the PHY switched back to RX_ON after it (192 µs TX-to-RX
  turnaround); deliveries are the PHY's data indications.

Beacon times come from the caller (the same law as asyncmsn's, independent draws).
"""

from __future__ import annotations

import numpy as np

from asyncmsn.radio.ns3 import lrwpan
from asyncmsn.radio.ns3.loader import compiled

DRIVER = r"""
#include "ns3/core-module.h"
#include "ns3/lr-wpan-module.h"
#include "ns3/mobility-module.h"
#include "ns3/propagation-module.h"
#include "ns3/spectrum-module.h"
#include "ns3/packet.h"
#include <vector>

namespace asyncmsn_validation {
using namespace ns3;
using namespace ns3::lrwpan;

struct Counts { double offered = 0, transmitted = 0, delivered = 0, busy = 0, failures = 0; };
static Counts g_counts;
static std::vector<Ptr<LrWpanNetDevice>> g_devices;
static std::vector<Ptr<Packet>> g_pending;
static const uint32_t kPayload = 15;   // + 9 header + 2 FCS = 26-byte PSDU, 32 on the air
static const uint32_t kPsdu = 26;

void CcaWrap(Ptr<LrWpanCsmaCa> csma, PhyEnumeration status) {
    if (status == IEEE_802_15_4_PHY_BUSY) g_counts.busy += 1;
    csma->PlmeCcaConfirm(status);
}
void Confirm(McpsDataConfirmParams p) {
    if (p.m_status == MacStatus::SUCCESS) g_counts.transmitted += 1;
    else if (p.m_status == MacStatus::CHANNEL_ACCESS_FAILURE) g_counts.failures += 1;
}
void Indication(McpsDataIndicationParams, Ptr<Packet>) { g_counts.delivered += 1; }

// ALOHA: the PHY alone.
void AlohaRx(uint32_t, Ptr<Packet>, uint8_t) { g_counts.delivered += 1; }
void AlohaTrx(uint32_t i, PhyEnumeration state) {
    if (state == IEEE_802_15_4_PHY_TX_ON && g_pending[i]) {
        Ptr<Packet> p = g_pending[i];
        g_pending[i] = nullptr;
        g_devices[i]->GetPhy()->PdDataRequest(p->GetSize(), p);
    }
}
void AlohaTxDone(uint32_t i, PhyEnumeration) {
    g_counts.transmitted += 1;
    g_devices[i]->GetPhy()->PlmeSetTRXStateRequest(IEEE_802_15_4_PHY_RX_ON);
}

void Beacon(uint32_t i, bool aloha) {
    g_counts.offered += 1;
    if (aloha) {
        g_pending[i] = Create<Packet>(kPsdu);  // the whole PSDU, FCS bytes included
        asyncmsn_lrwpan::ForceTx(g_devices[i]->GetPhy());
        return;
    }
    asyncmsn_lrwpan::Broadcast(g_devices[i]->GetMac(), Create<Packet>(kPayload));
}

std::vector<double> Run(const std::vector<double>& xy, const std::vector<double>& times,
                        const std::vector<int>& senders, bool aloha, bool fixedRss,
                        double rssDbm, double duration, unsigned seed) {
    RngSeedManager::SetSeed(1 + seed);
    RngSeedManager::SetRun(1 + seed);
    g_counts = Counts();
    g_devices.clear();
    size_t n = xy.size() / 2;
    g_pending.assign(n, nullptr);
    NodeContainer nodes;
    nodes.Create(n);
    Ptr<SingleModelSpectrumChannel> channel = CreateObject<SingleModelSpectrumChannel>();
    if (fixedRss) {
        Ptr<FixedRssLossModel> loss = CreateObject<FixedRssLossModel>();
        loss->SetRss(rssDbm);
        channel->AddPropagationLossModel(loss);
    } else {
        channel->AddPropagationLossModel(CreateObject<LogDistancePropagationLossModel>());
    }
    channel->SetPropagationDelayModel(CreateObject<ConstantSpeedPropagationDelayModel>());
    for (size_t i = 0; i < n; ++i) {
        Ptr<ConstantPositionMobilityModel> mob = CreateObject<ConstantPositionMobilityModel>();
        mob->SetPosition(Vector(xy[2 * i], xy[2 * i + 1], 0.0));
        Ptr<LrWpanNetDevice> dev =
            asyncmsn_lrwpan::AddDevice(nodes.Get(i), uint32_t(i), channel, mob);
        dev->GetMac()->SetMcpsDataConfirmCallback(MakeCallback(&Confirm));
        dev->GetMac()->SetMcpsDataIndicationCallback(MakeCallback(&Indication));
        g_devices.push_back(dev);
    }
    for (size_t i = 0; i < n; ++i) {
        Ptr<LrWpanNetDevice> dev = g_devices[i];
        Ptr<LrWpanCsmaCa> csma = dev->GetCsmaCa();
        asyncmsn_lrwpan::SetCsma(csma, 3, 5, 4);
        dev->GetPhy()->SetPlmeCcaConfirmCallback(MakeBoundCallback(&CcaWrap, csma));
        if (aloha) {
            Ptr<LrWpanPhy> phy = dev->GetPhy();
            phy->SetPdDataIndicationCallback(MakeCallback(&AlohaRx));
            phy->SetPlmeSetTRXStateConfirmCallback(MakeBoundCallback(&AlohaTrx, uint32_t(i)));
            phy->SetPdDataConfirmCallback(MakeBoundCallback(&AlohaTxDone, uint32_t(i)));
            Simulator::Schedule(Seconds(0), &LrWpanPhy::PlmeSetTRXStateRequest, phy,
                                IEEE_802_15_4_PHY_RX_ON);
        }
    }
    for (size_t k = 0; k < times.size(); ++k) {
        Simulator::Schedule(Seconds(times[k]), &Beacon, uint32_t(senders[k]), aloha);
    }
    Simulator::Stop(Seconds(duration));
    Simulator::Run();
    Simulator::Destroy();
    g_devices.clear();
    g_pending.clear();
    return {g_counts.offered, g_counts.transmitted, g_counts.delivered, g_counts.busy,
            g_counts.failures};
}
}  // namespace asyncmsn_validation
"""


def _load():
    # The device and frame helpers are the package's (asyncmsn.radio.ns3.lrwpan).
    lrwpan.load()
    return compiled("asyncmsn_validation", DRIVER)


def run(
    positions: np.ndarray,
    times: np.ndarray,
    senders: np.ndarray,
    aloha: bool,
    fixed_rss_dbm: float | None,
    duration: float,
    seed: int,
) -> dict:
    """Run one replication in ns-3.

    Args:
        positions: Node positions in metres, shape (n, 2).
        times: Beacon times in seconds, sorted, shape (k,).
        senders: The node of each beacon, shape (k,).
        aloha: Bypass the MAC (ALOHA) rather than use its CSMA-CA.
        fixed_rss_dbm: Received power of every copy in dBm; ``None`` for log-distance loss.
        duration: Simulated seconds.
        seed: ns-3's run number (its random streams).

    Returns:
        Counts: beacons offered and transmitted, copies delivered, busy assessments,
        access failures.
    """
    import cppyy

    driver = _load()
    vec_d, vec_i = cppyy.gbl.std.vector["double"], cppyy.gbl.std.vector["int"]
    out = driver.Run(
        vec_d(np.asarray(positions, dtype=float).ravel().tolist()),
        vec_d(np.asarray(times, dtype=float).tolist()),
        vec_i(np.asarray(senders, dtype=int).tolist()),
        bool(aloha),
        fixed_rss_dbm is not None,
        float(fixed_rss_dbm if fixed_rss_dbm is not None else 0.0),
        float(duration),
        int(seed),
    )
    offered, transmitted, delivered, busy, failures = list(out)
    return dict(
        offered=offered, transmitted=transmitted, delivered=delivered, busy=busy, failures=failures
    )
