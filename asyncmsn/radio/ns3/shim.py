"""The C++ side of the ns-3 backend: one ns-3 node per robot, driven step by step.

Three C++ sources, compiled once per process through ``cppyy.cppdef`` (``loader.compiled``):
``CORE`` (namespace ``asyncmsn_ns3``: the frames in flight and their copies' fates, the
stepping ``Advance``, the nodes' mobility, the partitions' per-link loss, the counts), and one
driver per ``radio.ns3.device`` with ``Setup``, ``Send`` and ``SetListening``: ``LRWPAN``
(``asyncmsn_ns3_lrwpan``) and ``WIFI`` (``asyncmsn_ns3_wifi``, 802.11g ad hoc; its drop-reason
map is in ``docs/radio.md``). ns-3's simulator is a process-wide singleton, so one
ns-3-backed simulation runs at a time per process; ``Setup`` destroys the previous one.

LR-WPAN: how it uses ns-3.44 (the device and frame helpers are ``lrwpan``'s, shared with
``validation/ns3``):

* ``aloha``: the MAC is bypassed on transmit (``lrwpan.ForceTx``), the PSDU handed to
  ``PdDataRequest`` at TX_ON and the PHY switched back to RX_ON after it.
* ``csma``: ``lrwpan.Broadcast`` (no acknowledgement); busy assessments counted by a wrapper
  around the PHY's CCA confirm that forwards to the CSMA-CA.

The fate of every LR-WPAN copy (frame × other node) is decided from the PHY's trace sources,
in this order of precedence (``docs/radio.md``, "ns-3 backend"):

* dropped at its first bit (``PhyRxDrop`` inside ``StartRx``): ``blocked`` if a partition cuts
  the link; ``receiver_down`` if the receiver is not listening (crashed or deaf); ``collided``
  if the receiver was transmitting or turning round to transmit, or locked on another frame,
  or if the copy alone would have passed ns-3's −5 dB lock threshold (other signals pushed
  its SINR below it); otherwise ``out_of_range`` (too weak on its own: SNR ≤ −5 dB);
* locked and then dropped at its end (``PhyRxEnd`` then ``PhyRxDrop``): ``receiver_down`` if
  not listening, ``collided`` if a signal at least as strong as the noise floor overlapped it
  or the receiver cancelled it to transmit, otherwise ``lost`` (the error model's draw
  against noise and weaker signals);
* passed up (ALOHA: the PHY's data indication; CSMA: the MAC's MCPS-DATA.indication):
  ``delivered`` (``receiver_down`` if the receiver stopped listening meanwhile); a frame the
  MAC silently discards is ``lost``.
"""

from __future__ import annotations

CORE = r"""
#include "ns3/core-module.h"
#include "ns3/mobility-module.h"
#include "ns3/propagation-module.h"
#include "ns3/packet.h"
#include <cmath>
#include <unordered_map>
#include <vector>

namespace asyncmsn_ns3 {
using namespace ns3;

// Mirrors asyncmsn.radio.channel.CopyStatus (checked from Python).
enum Status { DELIVERED = 0, LOST = 1, OUT_OF_RANGE = 2, RECEIVER_DOWN = 3, IN_FLIGHT = 4,
              COLLIDED = 5, BLOCKED = 6, N_STATUS = 7 };
struct Frame { int id; int src; int remaining; std::vector<char> done; };

std::vector<Ptr<ConstantAccelerationMobilityModel>> g_mob;
std::vector<char> g_listening;
std::unordered_map<uint64_t, Frame> g_frames;
std::vector<int> g_blocked;
Ptr<MatrixPropagationLossModel> g_matrix;
Ptr<PropagationLossModel> g_loss;
double g_snrDb0 = 0;  // SNR in dB of a copy received at 0 dB gain (the device's PSDs)
bool g_keepAll = false, g_stopOnDelivery = false;
double g_counts[N_STATUS];
double g_offered = 0, g_transmitted = 0, g_busy = 0, g_failures = 0;
EventId g_untilStop, g_earlyStop;
std::vector<int64_t> outTime;
std::vector<int> outFrame, outReceiver, outStatus;

void StopNow() { Simulator::Stop(); }
// Packet uids start at 0; 0 here means "none".
uint64_t Key(Ptr<const Packet> p) { return p->GetUid() + 1; }

// A fresh simulation of n nodes, each with its mobility model; every count cleared.
void Reset(int n, uint32_t seed, uint64_t run, bool keepAll) {
    Simulator::Destroy();
    RngSeedManager::SetSeed(seed);
    RngSeedManager::SetRun(run);
    g_mob.clear();
    for (int i = 0; i < n; ++i) g_mob.push_back(CreateObject<ConstantAccelerationMobilityModel>());
    g_listening.assign(size_t(n), 1);
    g_frames.clear();
    g_blocked.assign(size_t(n) * size_t(n), 0);
    g_keepAll = keepAll;
    g_stopOnDelivery = false;
    for (int s = 0; s < N_STATUS; ++s) g_counts[s] = 0;
    g_offered = g_transmitted = g_busy = g_failures = 0;
    outTime.clear(); outFrame.clear(); outReceiver.clear(); outStatus.clear();
}

// The channel's loss: fixed RSS (a dBm) or log-distance (exponent a, reference distance b m,
// reference loss c dB), then the per-link loss partitions cut (0 dB unless a link is cut).
Ptr<PropagationLossModel> MakeLoss(bool fixedRss, double a, double b, double c) {
    Ptr<PropagationLossModel> loss;
    if (fixedRss) {
        Ptr<FixedRssLossModel> fixed = CreateObject<FixedRssLossModel>();
        fixed->SetRss(a);
        loss = fixed;
    } else {
        Ptr<LogDistancePropagationLossModel> logd =
            CreateObject<LogDistancePropagationLossModel>();
        logd->SetPathLossExponent(a);
        logd->SetReference(b, c);
        loss = logd;
    }
    g_matrix = CreateObject<MatrixPropagationLossModel>();
    g_matrix->SetDefaultLoss(0.0);
    loss->SetNext(g_matrix);
    g_loss = loss;
    return loss;
}

void Register(Ptr<const Packet> p, int frame, int src) {
    g_offered += 1;
    g_frames[Key(p)] = Frame{frame, src, int(g_mob.size()) - 1,
                             std::vector<char>(g_mob.size(), 0)};
}
void Forget(uint64_t uid) { g_frames.erase(uid); }

void Resolve(uint32_t i, uint64_t uid, int status) {
    auto it = g_frames.find(uid);
    if (it == g_frames.end() || it->second.done[i]) return;
    it->second.done[i] = 1;
    g_counts[status] += 1;
    if (status == DELIVERED || g_keepAll) {
        outTime.push_back(Simulator::Now().GetNanoSeconds());
        outFrame.push_back(it->second.id);
        outReceiver.push_back(int(i));
        outStatus.push_back(status);
    }
    if (--it->second.remaining == 0) g_frames.erase(it);
    if (status == DELIVERED && g_stopOnDelivery && !g_earlyStop.IsPending()) {
        // After the events already due now: every copy of this instant comes out together.
        g_earlyStop = Simulator::ScheduleNow(&StopNow);
    }
}

bool Blocked(uint64_t uid, uint32_t i) {
    auto it = g_frames.find(uid);
    return it != g_frames.end() && g_blocked[size_t(it->second.src) * g_mob.size() + i] > 0;
}

// Copies of a frame no receiver's PHY reported (below its sensitivity): out of range, or
// blocked where a partition cut the link.
void Sweep(uint64_t uid) {
    auto it = g_frames.find(uid);
    if (it == g_frames.end()) return;
    int src = it->second.src;
    for (size_t i = 0; i < g_mob.size(); ++i) {
        if (int(i) != src && g_frames.count(uid) && !g_frames[uid].done[i])
            Resolve(uint32_t(i), uid, Blocked(uid, uint32_t(i)) ? BLOCKED : OUT_OF_RANGE);
    }
}

// The copy's SNR in dB on its own (its power against the noise floor, no interference).
double Snr(uint64_t uid, uint32_t i) {
    auto it = g_frames.find(uid);
    if (it == g_frames.end()) return -1e9;
    return g_snrDb0 + g_loss->CalcRxPower(0.0, g_mob[it->second.src], g_mob[i]);
}

// A device's beacon(node, frame id, extra bytes) at atNs, or now if that is past.
void ScheduleBeacon(void (*beacon)(uint32_t, int, uint32_t), int i, int frame, int64_t atNs,
                    int extraBytes) {
    int64_t delay = atNs - Simulator::Now().GetNanoSeconds();
    Simulator::Schedule(NanoSeconds(delay > 0 ? delay : 0), beacon, uint32_t(i), frame,
                        uint32_t(extraBytes));
}

// --- called from Python ---------------------------------------------------------------

// rows: m rows of (node, x, y, vx, vy, ax, ay) at ns-3's now, SI units.
void SetMotion(const double* rows, int m) {
    for (int k = 0; k < m; ++k) {
        const double* r = rows + 7 * k;
        Ptr<ConstantAccelerationMobilityModel> mob = g_mob[size_t(r[0])];
        mob->SetPosition(Vector(r[1], r[2], 0.0));
        mob->SetVelocityAndAcceleration(Vector(r[3], r[4], 0.0), Vector(r[5], r[6], 0.0));
    }
}

// Run every ns-3 event before untilNs (and those at untilNs already scheduled); with
// stopOnDelivery, stop after the instant of the first delivery instead. Returns ns-3's now.
int64_t Advance(int64_t untilNs, bool stopOnDelivery) {
    g_stopOnDelivery = stopOnDelivery;
    int64_t now = Simulator::Now().GetNanoSeconds();
    if (untilNs < now) untilNs = now;
    g_untilStop = Simulator::Schedule(NanoSeconds(untilNs - now), &StopNow);
    Simulator::Run();
    Simulator::Cancel(g_untilStop);
    Simulator::Cancel(g_earlyStop);
    return Simulator::Now().GetNanoSeconds();
}

void ClearOut() { outTime.clear(); outFrame.clear(); outReceiver.clear(); outStatus.clear(); }

// pairs: m (a, b) links, cut (delta +1) or restored (delta -1), both directions.
void CutLinks(const int* pairs, int m, int delta) {
    size_t n = g_mob.size();
    for (int k = 0; k < m; ++k) {
        int a = pairs[2 * k], b = pairs[2 * k + 1];
        for (int dir = 0; dir < 2; ++dir) {
            int& cut = g_blocked[size_t(a) * n + size_t(b)];
            cut += delta;
            g_matrix->SetLoss(g_mob[a], g_mob[b], cut > 0 ? 1000.0 : 0.0, false);
            std::swap(a, b);
        }
    }
}

std::vector<double> Counts() {
    std::vector<double> out{g_offered, g_transmitted, g_busy, g_failures};
    for (int s = 0; s < N_STATUS; ++s) out.push_back(g_counts[s]);
    return out;
}

// For tests: a node's position in ns-3 now (m), a copy's SNR alone (dB) and its
// propagation delay (ns), as ns-3 has them.
std::vector<double> Position(int i) {
    Vector p = g_mob[i]->GetPosition();
    return {p.x, p.y};
}
double SnrDb(int a, int b) { return g_snrDb0 + g_loss->CalcRxPower(0.0, g_mob[a], g_mob[b]); }
int64_t DelayNs(int a, int b) {
    Ptr<ConstantSpeedPropagationDelayModel> model =
        CreateObject<ConstantSpeedPropagationDelayModel>();
    return model->GetDelay(g_mob[a], g_mob[b]).GetNanoSeconds();
}
}  // namespace asyncmsn_ns3
"""

LRWPAN = r"""
#include "ns3/core-module.h"
#include "ns3/lr-wpan-module.h"
#include "ns3/mobility-module.h"
#include "ns3/propagation-module.h"
#include "ns3/spectrum-module.h"
#include "ns3/packet.h"
#include <deque>
#include <vector>

namespace asyncmsn_ns3_lrwpan {
using namespace ns3;
using namespace ns3::lrwpan;
using namespace asyncmsn_ns3;

static const int64_t kByteNs = 32000;  // 8 bits at 250 kbit/s
static const uint32_t kPpduHeader = 6;  // SHR (5 bytes) and PHR (1 byte)
static const uint32_t kMacOverhead = 11;  // 9-byte MAC header and 2-byte FCS

struct Device {
    Ptr<LrWpanNetDevice> dev;
    Ptr<Packet> pending;               // ALOHA: the PSDU waiting for TX_ON
    std::deque<uint64_t> queued;       // CSMA: uids handed to the MAC, in order
    uint64_t rxUid = 0;                // the frame the PHY is locked on
    uint64_t endUid = 0;               // the frame whose reception just ended
    bool interfered = false, cancelled = false, txing = false, switching = false;
    int air = 0;                       // signals as strong as the noise floor on the air here
};

static std::vector<Device> g_dev;
static bool g_aloha = true;
static uint32_t g_payload = 15;

// Signals at least as strong as the noise floor count as interference (``air``).
void AirDone(uint32_t i) { g_dev[i].air -= 1; }
void OnAir(uint32_t i, Ptr<const Packet> p, bool strong) {
    if (!strong) return;
    g_dev[i].air += 1;
    Simulator::Schedule(NanoSeconds(kByteNs * (kPpduHeader + p->GetSize())), &AirDone, i);
}

void TxBegin(uint32_t i, Ptr<const Packet> p) {
    g_dev[i].txing = true;
    g_dev[i].switching = false;
    g_transmitted += 1;
}
void TxEnd(uint32_t i, Ptr<const Packet>) { g_dev[i].txing = false; }

void RxBegin(uint32_t i, Ptr<const Packet> p) {
    Device& d = g_dev[i];
    d.rxUid = Key(p);
    d.interfered = d.air > 0;
    d.cancelled = false;
    OnAir(i, p, true);
}

void Finalize(uint32_t i, uint64_t uid) {
    if (g_dev[i].endUid == uid) {  // neither passed up nor dropped: the MAC discarded it
        g_dev[i].endUid = 0;
        Resolve(i, uid, LOST);
    }
}

void RxEnd(uint32_t i, Ptr<const Packet> p, double) {
    Device& d = g_dev[i];
    d.endUid = Key(p);
    d.rxUid = 0;
    Simulator::ScheduleNow(&Finalize, i, d.endUid);
}

void RxDrop(uint32_t i, Ptr<const Packet> p) {
    Device& d = g_dev[i];
    uint64_t uid = Key(p);
    bool listening = g_listening[i];
    if (uid == d.endUid) {  // locked, and spoiled by the end
        d.endUid = 0;
        int status = !listening ? RECEIVER_DOWN
                     : (d.cancelled || d.interfered) ? COLLIDED : LOST;
        Resolve(i, uid, status);
        return;
    }
    if (Blocked(uid, i)) {
        Resolve(i, uid, BLOCKED);  // no power worth counting on the air
        return;
    }
    int status;
    double snr = Snr(uid, i);
    if (!listening) status = RECEIVER_DOWN;
    else if (d.txing || d.switching || d.rxUid != 0) status = COLLIDED;
    else status = snr > -5.0 ? COLLIDED : OUT_OF_RANGE;  // alone it would have locked
    if (d.rxUid != 0 && snr >= 0.0) d.interfered = true;
    OnAir(i, p, snr >= 0.0);
    Resolve(i, uid, status);
}

void PassedUp(uint32_t i) {
    Device& d = g_dev[i];
    uint64_t uid = d.endUid;
    if (uid == 0) return;
    d.endUid = 0;
    Resolve(i, uid, g_listening[i] ? DELIVERED : RECEIVER_DOWN);
}
void AlohaRx(uint32_t i, uint32_t, Ptr<Packet>, uint8_t) { PassedUp(i); }
void Indication(uint32_t i, McpsDataIndicationParams, Ptr<Packet>) { PassedUp(i); }

void Confirm(uint32_t i, McpsDataConfirmParams params) {
    Device& d = g_dev[i];
    if (d.queued.empty()) return;
    uint64_t uid = d.queued.front();
    d.queued.pop_front();
    if (params.m_status != MacStatus::SUCCESS) {
        if (params.m_status == MacStatus::CHANNEL_ACCESS_FAILURE) g_failures += 1;
        Forget(uid);
    }
}
void CcaWrap(uint32_t i, Ptr<LrWpanCsmaCa> csma, PhyEnumeration status) {
    if (status == IEEE_802_15_4_PHY_BUSY) g_busy += 1;
    else g_dev[i].switching = true;
    csma->PlmeCcaConfirm(status);
}

void AlohaTrx(uint32_t i, PhyEnumeration state) {
    Device& d = g_dev[i];
    if (state == IEEE_802_15_4_PHY_TX_ON && d.pending) {
        Ptr<Packet> p = d.pending;
        d.pending = nullptr;
        d.dev->GetPhy()->PdDataRequest(p->GetSize(), p);
    }
}
void AlohaTxDone(uint32_t i, PhyEnumeration) {
    Device& d = g_dev[i];
    d.dev->GetPhy()->PlmeSetTRXStateRequest(g_listening[i] ? IEEE_802_15_4_PHY_RX_ON
                                                           : IEEE_802_15_4_PHY_TRX_OFF);
}

void Beacon(uint32_t i, int frame, uint32_t extra) {
    Device& d = g_dev[i];
    uint32_t payload = g_payload + extra;
    Ptr<Packet> p = Create<Packet>(g_aloha ? payload + kMacOverhead : payload);
    Register(p, frame, int(i));
    if (g_aloha) {
        if (d.rxUid != 0) d.cancelled = true;
        d.pending = p;
        asyncmsn_lrwpan::ForceTx(d.dev->GetPhy());
        return;
    }
    d.queued.push_back(Key(p));
    asyncmsn_lrwpan::Broadcast(d.dev->GetMac(), p);
}

// --- called from Python ---------------------------------------------------------------

void Setup(int n, bool aloha, bool fixedRss, double a, double b, double c, int payload,
           int minBe, int maxBe, int maxBackoffs, uint32_t seed, uint64_t run,
           int64_t streamBase, bool keepAll) {
    Reset(n, seed, run, keepAll);
    g_dev.assign(size_t(n), Device());
    g_aloha = aloha;
    g_payload = uint32_t(payload);
    Ptr<SingleModelSpectrumChannel> channel = CreateObject<SingleModelSpectrumChannel>();
    channel->AddPropagationLossModel(MakeLoss(fixedRss, a, b, c));
    channel->SetPropagationDelayModel(CreateObject<ConstantSpeedPropagationDelayModel>());
    LrWpanSpectrumValueHelper psd;
    g_snrDb0 = 10.0 * std::log10(
        LrWpanSpectrumValueHelper::TotalAvgPower(psd.CreateTxPowerSpectralDensity(0.0, 11), 11) /
        LrWpanSpectrumValueHelper::TotalAvgPower(psd.CreateNoisePowerSpectralDensity(11), 11));
    NodeContainer nodes;
    nodes.Create(n);
    for (int i = 0; i < n; ++i) {
        Device& d = g_dev[i];
        d.dev = asyncmsn_lrwpan::AddDevice(nodes.Get(i), uint32_t(i), channel, g_mob[i]);
        // Explicit streams: the automatic ones continue across runs in one process.
        d.dev->AssignStreams(streamBase + 16 * int64_t(i));
        Ptr<LrWpanMac> mac = d.dev->GetMac();
        mac->SetMcpsDataConfirmCallback(MakeBoundCallback(&Confirm, uint32_t(i)));
        mac->SetMcpsDataIndicationCallback(MakeBoundCallback(&Indication, uint32_t(i)));
        Ptr<LrWpanPhy> phy = d.dev->GetPhy();
        phy->TraceConnectWithoutContext("PhyTxBegin", MakeBoundCallback(&TxBegin, uint32_t(i)));
        phy->TraceConnectWithoutContext("PhyTxEnd", MakeBoundCallback(&TxEnd, uint32_t(i)));
        phy->TraceConnectWithoutContext("PhyRxBegin", MakeBoundCallback(&RxBegin, uint32_t(i)));
        phy->TraceConnectWithoutContext("PhyRxEnd", MakeBoundCallback(&RxEnd, uint32_t(i)));
        phy->TraceConnectWithoutContext("PhyRxDrop", MakeBoundCallback(&RxDrop, uint32_t(i)));
    }
    for (int i = 0; i < n; ++i) {
        Ptr<LrWpanNetDevice> dev = g_dev[i].dev;
        Ptr<LrWpanCsmaCa> csma = dev->GetCsmaCa();
        asyncmsn_lrwpan::SetCsma(csma, minBe, maxBe, maxBackoffs);
        Ptr<LrWpanPhy> phy = dev->GetPhy();
        phy->SetPlmeCcaConfirmCallback(MakeBoundCallback(&CcaWrap, uint32_t(i), csma));
        if (aloha) {
            phy->SetPdDataIndicationCallback(MakeBoundCallback(&AlohaRx, uint32_t(i)));
            phy->SetPlmeSetTRXStateConfirmCallback(MakeBoundCallback(&AlohaTrx, uint32_t(i)));
            phy->SetPdDataConfirmCallback(MakeBoundCallback(&AlohaTxDone, uint32_t(i)));
            Simulator::Schedule(Seconds(0), &LrWpanPhy::PlmeSetTRXStateRequest, phy,
                                IEEE_802_15_4_PHY_RX_ON);
        }
    }
}

void Send(int i, int frame, int64_t atNs, int extraBytes) {
    ScheduleBeacon(&Beacon, i, frame, atNs, extraBytes);
}

void SetListening(int i, bool listening) {
    Device& d = g_dev[i];
    g_listening[i] = listening;
    if (!g_aloha) {
        d.dev->GetMac()->SetRxOnWhenIdle(listening);
        return;
    }
    if (d.txing || d.pending) return;  // AlohaTxDone applies it
    if (!listening && d.rxUid != 0) d.cancelled = true;
    d.dev->GetPhy()->PlmeSetTRXStateRequest(listening ? IEEE_802_15_4_PHY_RX_ON
                                                      : IEEE_802_15_4_PHY_FORCE_TRX_OFF);
}
}  // namespace asyncmsn_ns3_lrwpan
"""


WIFI = r"""
#include "ns3/core-module.h"
#include "ns3/mobility-module.h"
#include "ns3/network-module.h"
#include "ns3/propagation-module.h"
#include "ns3/wifi-module.h"
#include <cmath>
#include <vector>

namespace asyncmsn_ns3_wifi {
using namespace ns3;
using namespace asyncmsn_ns3;

static const double kTxDbm = 16.0206;   // ns-3's default TxPowerStart/End
static const double kMinRssiDbm = -82;  // ThresholdPreambleDetectionModel's MinimumRssi
static const double kPreambleSnrDb = 4; // and its Threshold
static const uint16_t kEtherType = 0x88B5;  // IEEE local experimental

struct Device {
    Ptr<WifiNetDevice> dev;
    uint64_t rxUid = 0, endUid = 0;
    bool interfered = false;
};
static std::vector<Device> g_dev;
static uint32_t g_payload = 15;

void TxBegin(uint32_t, Ptr<const Packet> p, double) {
    if (g_frames.count(Key(p))) g_transmitted += 1;
}
// Every copy has ended 100 us after the frame (30 km at c): the unreported ones were too weak.
void TxEnd(uint32_t, Ptr<const Packet> p) {
    Simulator::Schedule(MicroSeconds(100), &Sweep, Key(p));
}
void MacDrop(uint32_t, Ptr<const Packet> p) {
    if (g_frames.count(Key(p))) {
        g_failures += 1;
        Forget(Key(p));
    }
}

void RxBegin(uint32_t i, Ptr<const Packet> p, RxPowerWattPerChannelBand) {
    g_dev[i].rxUid = Key(p);
    g_dev[i].interfered = false;
}
void Finalize(uint32_t i, uint64_t uid) {
    Device& d = g_dev[i];
    if (d.endUid != uid) return;
    d.endUid = 0;
    Resolve(i, uid, !g_listening[i] ? RECEIVER_DOWN : d.interfered ? COLLIDED : LOST);
}
void RxEnd(uint32_t i, Ptr<const Packet> p) {
    Device& d = g_dev[i];
    d.endUid = Key(p);
    d.rxUid = 0;
    Simulator::ScheduleNow(&Finalize, i, d.endUid);
}
bool Received(uint32_t i, Ptr<NetDevice>, Ptr<const Packet> p, uint16_t, const Address&) {
    Device& d = g_dev[i];
    uint64_t uid = Key(p);
    if (d.endUid == uid) d.endUid = 0;
    Resolve(i, uid, g_listening[i] ? DELIVERED : RECEIVER_DOWN);
    return true;
}
void RxDrop(uint32_t i, Ptr<const Packet> p, WifiPhyRxfailureReason reason) {
    Device& d = g_dev[i];
    uint64_t uid = Key(p);
    if (Blocked(uid, i)) {
        Resolve(i, uid, BLOCKED);
        return;
    }
    double snr = Snr(uid, i);
    if (d.rxUid != 0 && d.rxUid != uid && snr >= 0.0) d.interfered = true;
    if (d.rxUid == uid) d.rxUid = 0;
    int status;
    if (!g_listening[i]) {
        status = RECEIVER_DOWN;
    } else {
        switch (reason) {
        case TXING: case RECEPTION_ABORTED_BY_TX: case SIGNAL_DETECTION_ABORTED_BY_TX:
        case RXING: case BUSY_DECODING_PREAMBLE: case PREAMBLE_DETECTION_PACKET_SWITCH:
        case FRAME_CAPTURE_PACKET_SWITCH:
            status = COLLIDED;
            break;
        case POWERED_OFF: case SLEEPING:
            status = RECEIVER_DOWN;
            break;
        case PREAMBLE_DETECT_FAILURE: {
            // Alone, would the preamble have been detected? Then other signals spoiled it.
            double rssi = kTxDbm + g_loss->CalcRxPower(0.0, g_mob[g_frames[uid].src], g_mob[i]);
            status = (snr >= kPreambleSnrDb && rssi >= kMinRssiDbm) ? COLLIDED : OUT_OF_RANGE;
            break;
        }
        default:  // a header that failed to decode: interference or noise
            status = d.interfered ? COLLIDED : LOST;
        }
    }
    Resolve(i, uid, status);
}

void Beacon(uint32_t i, int frame, uint32_t extra) {
    Ptr<Packet> p = Create<Packet>(g_payload + extra);
    Register(p, frame, int(i));
    g_dev[i].dev->Send(p, g_dev[i].dev->GetBroadcast(), kEtherType);
}

// --- called from Python (the LR-WPAN driver's signature; the MAC arguments are unused) ---

void Setup(int n, bool, bool fixedRss, double a, double b, double c, int payload, int, int,
           int, uint32_t seed, uint64_t run, int64_t streamBase, bool keepAll) {
    Reset(n, seed, run, keepAll);
    g_dev.assign(size_t(n), Device());
    g_payload = uint32_t(payload);
    Ptr<YansWifiChannel> channel = CreateObject<YansWifiChannel>();
    channel->SetPropagationLossModel(MakeLoss(fixedRss, a, b, c));
    channel->SetPropagationDelayModel(CreateObject<ConstantSpeedPropagationDelayModel>());
    YansWifiPhyHelper phy;
    phy.SetChannel(channel);
    WifiHelper wifi;
    wifi.SetStandard(WIFI_STANDARD_80211g);
    wifi.SetRemoteStationManager("ns3::ConstantRateWifiManager", "DataMode",
                                 StringValue("ErpOfdmRate6Mbps"), "ControlMode",
                                 StringValue("ErpOfdmRate6Mbps"), "NonUnicastMode",
                                 StringValue("ErpOfdmRate6Mbps"));
    WifiMacHelper mac;
    mac.SetType("ns3::AdhocWifiMac");
    NodeContainer nodes;
    nodes.Create(n);
    for (int i = 0; i < n; ++i) nodes.Get(i)->AggregateObject(g_mob[i]);
    NetDeviceContainer devices = wifi.Install(phy, mac, nodes);
    // Explicit streams: the automatic ones continue across runs in one process.
    WifiHelper::AssignStreams(devices, streamBase);
    double noiseDbm = -174.0 + 10.0 * std::log10(20e6) + 7.0;  // 20 MHz, noise figure 7 dB
    g_snrDb0 = kTxDbm - noiseDbm;
    for (int i = 0; i < n; ++i) {
        Device& d = g_dev[i];
        d.dev = DynamicCast<WifiNetDevice>(devices.Get(i));
        d.dev->SetReceiveCallback(MakeBoundCallback(&Received, uint32_t(i)));
        Ptr<WifiPhy> wphy = d.dev->GetPhy();
        wphy->TraceConnectWithoutContext("PhyTxBegin", MakeBoundCallback(&TxBegin, uint32_t(i)));
        wphy->TraceConnectWithoutContext("PhyTxEnd", MakeBoundCallback(&TxEnd, uint32_t(i)));
        wphy->TraceConnectWithoutContext("PhyRxBegin", MakeBoundCallback(&RxBegin, uint32_t(i)));
        wphy->TraceConnectWithoutContext("PhyRxEnd", MakeBoundCallback(&RxEnd, uint32_t(i)));
        wphy->TraceConnectWithoutContext("PhyRxDrop", MakeBoundCallback(&RxDrop, uint32_t(i)));
        d.dev->GetMac()->TraceConnectWithoutContext("MacTxDrop",
                                                     MakeBoundCallback(&MacDrop, uint32_t(i)));
    }
}

void Send(int i, int frame, int64_t atNs, int extraBytes) {
    ScheduleBeacon(&Beacon, i, frame, atNs, extraBytes);
}

// The receiver stays on (it senses the medium for its own frames); copies reaching a robot
// that does not listen end as receiver_down.
void SetListening(int i, bool listening) { g_listening[i] = listening; }

// For tests: ns-3's airtime of a broadcast of payload bytes (ns).
int64_t AirtimeNs(int payload) {
    WifiTxVector vector;
    vector.SetMode(WifiMode("ErpOfdmRate6Mbps"));
    vector.SetPreambleType(WIFI_PREAMBLE_LONG);
    vector.SetChannelWidth(20);
    uint32_t size = uint32_t(payload) + 24 + 8 + 4;  // MAC header, LLC/SNAP, FCS
    return WifiPhy::CalculateTxDuration(size, vector, WIFI_PHY_BAND_2_4GHZ).GetNanoSeconds();
}
}  // namespace asyncmsn_ns3_wifi
"""


def load():
    """The compiled ``asyncmsn_ns3`` core (ns-3 loaded once per process)."""
    from asyncmsn.radio.ns3.loader import compiled

    return compiled("asyncmsn_ns3", CORE)


def device(name: str):
    """The compiled driver of ``radio.ns3.device`` ``name`` (``Setup``, ``Send``, ...)."""
    from asyncmsn.radio.ns3 import lrwpan
    from asyncmsn.radio.ns3.loader import compiled

    load()
    if name == "lrwpan":
        lrwpan.load()
        return compiled("asyncmsn_ns3_lrwpan", LRWPAN)
    if name == "wifi_adhoc":
        return compiled("asyncmsn_ns3_wifi", WIFI)
    raise ValueError(f"unknown ns-3 device {name!r}")
