"""What asyncmsn knows of ns-3.44's LR-WPAN API, in C++, shared by the backend and validation.

``validation/ns3/ns3_side.py`` (the standalone ns-3 script) and ``shim`` (the backend) build
their devices and send their frames through these functions, so that both use ns-3 the same
way:

* ``AddDevice``: an ``LrWpanNetDevice`` on a node with a 16-bit short address ``i + 1``, on
  the given spectrum channel and mobility model, PAN 0 (0 dBm, channel 11, ns-3's default
  sensitivity −106.58 dBm, RX on when idle).
* ``SetCsma``: the unslotted CSMA-CA's macMinBE, macMaxBE and macMaxCSMABackoffs.
* ``Broadcast``: ``McpsDataRequest`` to the broadcast address, short addressing, no ACK.
* ``ForceTx``: ALOHA's transmit path, bypassing the MAC (forcing the CCA idle crashes 3.44):
  the PHY forced off, which cancels a reception at once, then to TX_ON (immediate from off);
  the caller hands the PSDU to ``PdDataRequest`` at the TX_ON confirm.
"""

from __future__ import annotations

SOURCE = r"""
#include "ns3/core-module.h"
#include "ns3/lr-wpan-module.h"
#include "ns3/mobility-module.h"
#include "ns3/spectrum-module.h"
#include "ns3/packet.h"
#include <cstdio>

namespace asyncmsn_lrwpan {
using namespace ns3;
using namespace ns3::lrwpan;

Ptr<LrWpanNetDevice> AddDevice(Ptr<Node> node, uint32_t i, Ptr<SpectrumChannel> channel,
                               Ptr<MobilityModel> mobility) {
    Ptr<LrWpanNetDevice> dev = CreateObject<LrWpanNetDevice>();
    char address[6];
    std::snprintf(address, sizeof(address), "%02x:%02x", unsigned((i + 1) >> 8),
                  unsigned((i + 1) & 0xff));
    dev->SetAddress(Mac16Address(address));
    dev->SetChannel(channel);
    dev->GetPhy()->SetMobility(mobility);
    node->AddDevice(dev);
    node->AggregateObject(mobility);
    dev->GetMac()->SetPanId(0);
    return dev;
}

void SetCsma(Ptr<LrWpanCsmaCa> csma, int minBe, int maxBe, int maxBackoffs) {
    csma->SetMacMinBE(uint8_t(minBe));
    csma->SetMacMaxBE(uint8_t(maxBe));
    csma->SetMacMaxCSMABackoffs(uint8_t(maxBackoffs));
}

void Broadcast(Ptr<LrWpanMac> mac, Ptr<Packet> p) {
    McpsDataRequestParams params;
    params.m_srcAddrMode = SHORT_ADDR;
    params.m_dstAddrMode = SHORT_ADDR;
    params.m_dstPanId = 0;
    params.m_dstAddr = Mac16Address("ff:ff");
    params.m_msduHandle = 0;
    params.m_txOptions = 0;
    mac->McpsDataRequest(params, p);
}

void ForceTx(Ptr<LrWpanPhy> phy) {
    // TX_ON forced during a reception leaves 3.44's PHY in BUSY_RX without a packet if the
    // frame ends within the turnaround (a crash at the next arrival): switch off first.
    phy->PlmeSetTRXStateRequest(IEEE_802_15_4_PHY_FORCE_TRX_OFF);
    phy->PlmeSetTRXStateRequest(IEEE_802_15_4_PHY_TX_ON);
}
}  // namespace asyncmsn_lrwpan
"""


def load():
    """The compiled ``asyncmsn_lrwpan`` namespace (ns-3 loaded once per process)."""
    from asyncmsn.radio.ns3.loader import compiled

    return compiled("asyncmsn_lrwpan", SOURCE)
