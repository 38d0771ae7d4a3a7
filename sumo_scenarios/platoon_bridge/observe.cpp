// The bridge's loop in compiled code over libsumo's C++ API, inside the Python process that
// runs the simulation: the measures of every run and, where a server drives, who drives each
// driven vehicle, the request's columns and the answer's application.
//
// Why: in Python the per-vehicle reads, measures and decisions cost 1.3–2.7× SUMO alone on a
// city network without a server and 5–6× with one (issue 18 asks 1.5× and 4× at most).
// What: exactly `sumo_rules._run`'s loop (the Python loop is the reference;
// `tests/sumo/test_sumo_rules.py` holds both to the same summary), one call per simulation step
// (`obs_step`), then the request serialized as the server's protobuf message (`obs_req_encode`)
// and one call reading and applying its serialized answer (`obs_apply_answer`): neither passes
// through Python objects.
// How it meets the simulation: the module is linked against the `_libsumo` extension that Python
// has already loaded (`observe.py` builds it), so its libsumo:: calls act on the same simulation
// as the Python ones.
//
// Interface: plain C (ctypes). Strings in and out are UTF-8; lists of strings are NUL-separated.
// Every libsumo exception is caught at the boundary: a call returns -1 and `obs_error` says why.

#include <libsumo/Edge.h>
#include <libsumo/Lane.h>
#include <libsumo/Simulation.h>
#include <libsumo/TrafficLight.h>
#include <libsumo/Vehicle.h>
#include <libsumo/VehicleType.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <exception>
#include <list>
#include <tuple>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <utility>
#include <vector>

namespace {

// --- platoon.v1.StepRequest / StepResponse in protobuf's wire format (proto3: repeated scalars
// packed, in field order, zero scalars left out — what protobuf itself writes, byte for byte;
// tests/sumo/test_sumo_rules.py compares the two). Why here: built in Python from the request's
// columns, a city's request and answer cost more than the server's model (13 columns of Python
// floats made and read back each step); as bytes they pass through Python untouched.

void put_varint(std::string& out, unsigned long long x) {
    while (x >= 0x80) {
        out += static_cast<char>((x & 0x7f) | 0x80);
        x >>= 7;
    }
    out += static_cast<char>(x);
}

void put_tag(std::string& out, int field, int wire_type) {
    put_varint(out, (static_cast<unsigned long long>(field) << 3) | static_cast<unsigned>(wire_type));
}

void put_doubles(std::string& out, int field, const std::vector<double>& xs) {
    if (xs.empty()) return;
    put_tag(out, field, 2);
    put_varint(out, 8 * xs.size());
    const size_t at = out.size();
    out.resize(at + 8 * xs.size());
    std::memcpy(&out[at], xs.data(), 8 * xs.size());   // little-endian IEEE 754, as the wire
}

template <class T>
void put_varints(std::string& out, int field, const std::vector<T>& xs) {
    if (xs.empty()) return;
    std::string body;
    for (T x : xs) put_varint(body, static_cast<unsigned long long>(x));
    put_tag(out, field, 2);
    put_varint(out, body.size());
    out += body;
}

// The server's answer cannot be read, or does not fit the request (nothing was applied).
struct BadAnswer : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// A StepResponse, read: the fields the bridge uses; unknown fields skipped, either encoding of a
// repeated scalar (packed or not) accepted, as protobuf's parsers do.
struct Answer {
    unsigned long long step_index = 0, new_vehicles = 0, ended_freed = 0, out_of_domain = 0,
                       emergency_braking = 0;
    std::vector<double> acceleration, model_weight;
    std::vector<unsigned char> limited;
};

struct Reader {
    const unsigned char* p;
    const unsigned char* end;

    [[noreturn]] static void bad(const std::string& what) {
        throw BadAnswer("malformed StepResponse: " + what);
    }
    unsigned long long varint() {
        unsigned long long x = 0;
        for (int shift = 0; shift < 64; shift += 7) {
            if (p >= end) bad("truncated varint");
            const unsigned char b = *p++;
            x |= static_cast<unsigned long long>(b & 0x7f) << shift;
            if (!(b & 0x80)) return x;
        }
        bad("varint longer than 10 bytes");
    }
    const unsigned char* take(unsigned long long n) {
        if (n > static_cast<unsigned long long>(end - p)) bad("truncated field");
        const unsigned char* at = p;
        p += n;
        return at;
    }
    double fixed64() {
        double x;
        std::memcpy(&x, take(8), 8);
        return x;
    }
};

Answer parse_answer(const unsigned char* buf, long long len) {
    Answer a;
    Reader r{buf, buf + len};
    auto doubles = [&](int wt, std::vector<double>& out) {
        if (wt == 1) {
            out.push_back(r.fixed64());
        } else if (wt == 2) {
            const unsigned long long n = r.varint();
            if (n % 8) Reader::bad("packed doubles of " + std::to_string(n) + " bytes");
            const unsigned char* at = r.take(n);
            const size_t k = out.size();
            out.resize(k + n / 8);
            std::memcpy(out.data() + k, at, n);
        } else {
            Reader::bad("wire type " + std::to_string(wt) + " for a double");
        }
    };
    while (r.p < r.end) {
        const unsigned long long tag = r.varint();
        const int field = static_cast<int>(tag >> 3), wt = static_cast<int>(tag & 7);
        if (field == 2) {
            doubles(wt, a.acceleration);
        } else if (field == 6) {
            doubles(wt, a.model_weight);
        } else if (field == 3 && wt == 2) {
            const unsigned long long n = r.varint();
            Reader sub{r.take(n), r.p};
            while (sub.p < sub.end) a.limited.push_back(sub.varint() != 0);
        } else if (field == 3 && wt == 0) {
            a.limited.push_back(r.varint() != 0);
        } else if (wt == 0) {
            const unsigned long long x = r.varint();
            if (field == 1) a.step_index = x;
            else if (field == 4) a.new_vehicles = x;
            else if (field == 5) a.ended_freed = x;
            else if (field == 7) a.out_of_domain = x;
            else if (field == 8) a.emergency_braking = x;
        } else if (wt == 1) {
            r.take(8);
        } else if (wt == 2) {
            r.take(r.varint());
        } else if (wt == 5) {
            r.take(4);
        } else {
            Reader::bad("wire type " + std::to_string(wt) + " (field " + std::to_string(field) + ")");
        }
    }
    return a;
}


// The constants of scenario.py (passed in by observe.py so that there is one source of each).
struct Constants {
    double lookahead, free_gap, stop_below, moving_above, speed_tolerance;
    int logged_events;
};

struct LaneFacts {
    double length;
    bool internal, controlled, merge, beside;
};

// A vType's parameters (`_Types.get`: accel, decel, max(emergencyDecel, decel), minGap,
// max(tau, 1e-3), length) and, when a server drives, how much lower SUMO's own speed must be
// before SUMO drives (`yield_tolerance`).
struct VType {
    double accel, decel, edecel, min_gap, tau, length, yield_tol;
};

// What the observer keeps of one vehicle, from its departure on (Python's dicts `type_of`,
// `moved`, `start_x`, `last_speed`, `last_lane`, `edge_of` and sets `observed`, `watched`, in one
// record: one hash lookup per vehicle and step instead of one per dict). The `has_*` flags are
// a key's presence in the Python dict (arrivals and teleports remove some keys).
struct Vehicle {
    std::string id, type;
    bool moved = false, observed = false, watched = false;
    bool has_last_speed = false, has_last_lane = false, has_edge_of = false;
    double start_x = 0.0, last_speed = 0.0;
    std::string last_lane, edge_of;
    std::list<Vehicle*>::iterator in_watched;
    long long seen_at = -1;   // the step whose row `row` is
    size_t row = 0;
    // Its speed this step and the step before, where it had one (Python's `speeds` and
    // `prev_speeds`): `now_step` is the step of `now`.
    double now = 0.0, prev = 0.0;
    long long now_step = -1;
    bool prev_valid = false;
    // Driving (a server commands): `ctrl`, the proto id (IdMap: 0 = none), `with_stops`, the
    // command made at step `cmd_step` (Python's `commanded`), `yielding` (with the model's
    // speed and `yield_until`), and whether a command is in force (`driver.commanding`).
    bool in_ctrl = false, with_stops = false, yielding = false, has_yield_until = false;
    bool commanding = false;
    bool cmd_limited = false;   // the server limited the answer commanded last (`limited_cmds`)
    std::list<Vehicle*>::iterator in_ctrl_list;
    unsigned long long num = 0;
    long long cmd_step = -1;
    double cmd = 0.0, yield_speed = 0.0, yield_until = 0.0;
};

void json_string(std::string& out, const std::string& s) {
    out += '"';
    for (unsigned char c : s) {
        if (c == '"' || c == '\\') {
            out += '\\';
            out += static_cast<char>(c);
        } else if (c < 0x20) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\u%04x", c);
            out += buf;
        } else {
            out += static_cast<char>(c);
        }
    }
    out += '"';
}

void json_number(std::string& out, double x) {
    if (!std::isfinite(x)) {
        out += "null";
        return;
    }
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", x);
    out += buf;
}

// Python's `%` for a positive divisor: the result has the divisor's sign.
double py_mod(double x, double c) {
    double r = std::fmod(x, c);
    if (r != 0.0 && r < 0.0) r += c;
    return r;
}

std::string fmt_g(double x) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", x);
    return buf;
}

std::string fmt_2f(double x) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.2f", x);
    return buf;
}

struct Observer {
    Constants k;
    bool record, ring, per_edge;
    double dt;
    std::unordered_set<std::string> observed_types;
    std::unordered_map<std::string, double> edge_start;   // ring: where each edge starts
    double ring_length = 0.0;
    std::vector<std::string> edges;                         // per_edge: the normal edges
    std::unordered_map<std::string, std::unordered_set<std::string>> on_edge;
    // Signals: incoming lane → [(internal or outgoing lane, light, link index)].
    std::unordered_map<std::string, std::vector<std::tuple<std::string, std::string, int>>> links;
    std::unordered_map<std::string, std::string> tls_state;
    double tls_state_at = -1.0;

    std::unordered_map<std::string, LaneFacts> lane_facts;
    std::unordered_map<std::string, VType> vtypes;
    // Every vehicle that departed (its record's address is stable: unordered_map nodes stay).
    std::unordered_map<std::string, Vehicle> vehicles;
    std::list<Vehicle*> watched;   // observed vehicles now in the network, in insertion order
    std::unordered_set<std::string> seen_collisions;

    // Per step: what each vehicle answered (the storage is reused from step to step).
    struct Row {
        Vehicle* veh = nullptr;
        double v = 0.0, x = 0.0;
        std::string leader, lane, road;
        double gap = 0.0, allowed = 0.0, pos = 0.0, own = 0.0;
        int signals = 0;
        bool has_signals = false;
        const LaneFacts* facts = nullptr;   // its lane's (observed vehicles)
    };
    std::vector<Row> rows;
    size_t nrows = 0;

    // --- Driving: a server commands the vehicles of the driven vTypes (sumo_rules._run's loop
    // with a session; the constants are sumo_rules.py's).
    struct Range {
        double low, high, margin;
    };
    struct DriveConfig {
        std::unordered_set<std::string> driven_types;
        std::unordered_map<std::string, std::string> twins;   // vType → its bounding twin
        std::unordered_map<std::string, bool> dawdles;       // vType → its model dawdles
        bool default_dawdles = false;
        std::unordered_map<std::string, double> steppings;   // vType → IDM stepping (sumo-idm)
        bool send_steppings = false;
        bool has_domain = false;
        Range speed{}, delta_v{}, spacing{};
        std::vector<std::pair<double, Range>> bands;         // the spacing's speed bands
        double reach_m = INFINITY, no_leader_length = 0.0, leader_length_as = NAN;
        double command_tolerance = 1e-6, yield_tolerance = 1e-3, yield_hold = 2.0;
        double planning_margin = 10.0;
        int speed_mode = 27;
    } d;
    bool driving_configured = false;   // obs_drive was called
    bool driving = false;              // … and the server has not been lost
    std::list<Vehicle*> ctrl;          // driven vehicles now in the network, in insertion order
    std::vector<Vehicle*> commanded_vec, yielding_vec, commanding_vec;
    unsigned long long next_num = 1;
    std::vector<unsigned long long> ended;   // proto ids ended since the last request
    std::unordered_map<std::string, std::pair<std::string, std::string>> internal_paths;
    bool internal_paths_read = false;
    // `_LaneInfo.plain_ahead`'s tables: links into each lane, and per (lane, next edge) the
    // plain link's target lane and way length (`plain_len` < 0: not plain).
    std::unordered_map<std::string, int> into;
    bool into_read = false;
    std::unordered_map<std::string, std::pair<std::string, double>> plain;
    // This step's request, one entry per driven vehicle (the order of `watched`).
    std::vector<Vehicle*> req_veh;
    std::vector<std::string> req_who;          // "" (the model) or the share SUMO drives
    std::vector<unsigned long long> req_ids;
    std::vector<unsigned char> req_has;
    std::vector<double> req_cols[13];          // v lv s ll allowed accel decel edecel mingap tau ldecel laccel stepping
    std::string req_names;                     // NUL-separated
    std::string wire;                          // the request, serialized (encode)
    // Share accounting: vType → counter name → count (scenario.SHARES, "share:input",
    // "server_limited"); SUMO's changes in all and by vType; by size.
    std::unordered_map<std::string, std::unordered_map<std::string, long long>> shares;
    std::unordered_map<std::string, long long> sumo_changed, sumo_changed_by_size;
    std::unordered_map<std::string, std::unordered_map<std::string, long long>> sumo_changed_by_vtype;
    long long driven_vehicles = 0, driven_vehicle_steps = 0, max_driven = 0, commanded_steps = 0,
              server_limited = 0, commanded_speed_violations = 0, commanded_brakings = 0,
              overlaps = 0;
    double driven_speed_sum = 0.0;

    // Results (the fields of ScenarioResult of the same names).
    long long steps_seen = 0, departed = 0, arrived = 0, teleports = 0, vehicle_steps = 0,
              stops = 0, observed_steps = 0, speed_violations = 0, emergency_brakings = 0,
              free_steps = 0, speed_std_steps = 0;
    double speed_sum = 0.0, speed_std_sum = 0.0, max_over_allowed = 0.0, max_decel = 0.0,
           min_gap = INFINITY, free_speed_sum = 0.0;
    std::unordered_map<std::string, long long> edge_entries;
    std::vector<std::string> edge_order;   // edge_entries' keys in insertion order
    std::vector<double> samples;           // (t, x, v) triples
    std::string events;                    // JSON lines for the Python side, per step
    std::string error;

    static std::string rpartition_head(const std::string& s) {
        auto p = s.rfind('_');
        return p == std::string::npos ? std::string() : s.substr(0, p);
    }

    void log(const std::string& msg) {
        events += "{\"log\":";
        json_string(events, msg);
        events += "}\n";
    }

    void count_edge(const std::string& e, long long n) {
        auto it = edge_entries.find(e);
        if (it == edge_entries.end()) {
            edge_entries.emplace(e, n);
            edge_order.push_back(e);
        } else {
            it->second += n;
        }
    }

    const VType& vtype(const std::string& tid) {
        auto it = vtypes.find(tid);
        if (it == vtypes.end()) {
            namespace T = libsumo;
            const double decel = T::VehicleType::getDecel(tid);
            VType p{T::VehicleType::getAccel(tid), decel,
                    std::max(T::VehicleType::getEmergencyDecel(tid), decel),
                    T::VehicleType::getMinGap(tid), std::max(T::VehicleType::getTau(tid), 1e-3),
                    T::VehicleType::getLength(tid), d.yield_tolerance};
            if (driving_configured && !d.twins.count(tid)) {
                auto m = d.dawdles.find(tid);
                if (m == d.dawdles.end() ? d.default_dawdles : m->second)
                    p.yield_tol += T::VehicleType::getImperfection(tid) * p.accel * dt;
            }
            it = vtypes.emplace(tid, p).first;
        }
        return it->second;
    }

    // `_LaneInfo.yields`: one of the lane's links has no priority or is a minor link, a stop
    // sign or an all-way stop.
    static bool yields(const std::string& lane) {
        for (const auto& link : libsumo::Lane::getLinks(lane)) {
            if (!link.hasPrio) return true;
            if (link.state == "m" || link.state == "s" || link.state == "=") return true;
        }
        return false;
    }

    // `_LaneInfo.merge_zone`.
    static bool merge_zone(const std::string& lane) {
        auto p = lane.rfind('_');
        if (p == std::string::npos || p == 0) return false;
        std::string edge = lane.substr(0, p), idx = lane.substr(p + 1);
        if (edge[0] == ':' || idx.empty()) return false;
        for (char c : idx)
            if (c < '0' || c > '9') return false;
        int n = libsumo::Edge::getLaneNumber(edge);
        std::vector<bool> ends(n);
        bool any = false, all = true;
        for (int i = 0; i < n; ++i) {
            ends[i] = libsumo::Lane::getLinks(edge + "_" + std::to_string(i)).empty();
            any = any || ends[i];
            all = all && ends[i];
        }
        if (!any || all) return false;
        int i = std::stoi(idx);
        for (int j = i - 1; j <= i + 1; ++j)
            if (j >= 0 && j < n && ends[j]) return true;
        return false;
    }

    // `_LaneInfo.beside`: a normal lane of an edge of two or more lanes.
    static bool beside(const std::string& lane) {
        const std::string edge = rpartition_head(lane);
        return !edge.empty() && edge[0] != ':' && libsumo::Edge::getLaneNumber(edge) > 1;
    }

    const LaneFacts& facts(const std::string& lane) {
        auto it = lane_facts.find(lane);
        if (it == lane_facts.end()) {
            LaneFacts f{libsumo::Lane::getLength(lane), !lane.empty() && lane[0] == ':',
                        yields(lane) || links.count(lane) != 0, merge_zone(lane), beside(lane)};
            it = lane_facts.emplace(lane, f).first;
        }
        return it->second;
    }

    // `_Signals.passed_red`: the light and link a vehicle entered at red, if it did.
    bool passed_red(const std::string& prev_lane, const std::string& lane, double now,
                    std::string& tls_out, int& k_out) {
        auto it = links.find(prev_lane);
        if (it == links.end()) return false;
        for (const auto& [target, tls, k] : it->second) {
            if (target != lane) continue;
            if (tls_state_at != now) {
                tls_state.clear();
                tls_state_at = now;
            }
            auto s = tls_state.find(tls);
            if (s == tls_state.end())
                s = tls_state.emplace(tls, libsumo::TrafficLight::getRedYellowGreenState(tls)).first;
            if (k < static_cast<int>(s->second.size())) {
                char c = s->second[k];
                if (c == 'r' || c == 'R' || c == 'u') {
                    tls_out = tls;
                    k_out = k;
                    return true;
                }
            }
            return false;
        }
        return false;
    }

    Vehicle* find(const std::string& vid) {
        auto it = vehicles.find(vid);
        return it == vehicles.end() ? nullptr : &it->second;
    }

    void start_watching(Vehicle& veh) {
        if (observed_types.count(veh.type) && !veh.watched) {
            veh.watched = true;
            veh.in_watched = watched.insert(watched.end(), &veh);
        }
        if (driving && d.driven_types.count(veh.type) && !veh.in_ctrl) {
            veh.in_ctrl = true;
            veh.in_ctrl_list = ctrl.insert(ctrl.end(), &veh);
        }
    }

    void stop_watching(Vehicle& veh) {
        if (veh.watched) {
            watched.erase(veh.in_watched);
            veh.watched = false;
        }
    }

    // Removes `veh` from ctrl; whether it was there (Python's `ctrl.pop(vid, 0) is None`).
    bool leave_ctrl(Vehicle& veh) {
        if (!veh.in_ctrl) return false;
        ctrl.erase(veh.in_ctrl_list);
        veh.in_ctrl = false;
        return true;
    }

    // Python's `prev_speeds.get(vid)` at step `t`: the speed of the step before, if it had one.
    static bool prev_speed(const Vehicle& v, long long t, double& out) {
        if (v.now_step == t) {
            out = v.prev;
            return v.prev_valid;
        }
        if (v.now_step == t - 1) {
            out = v.now;
            return true;
        }
        return false;
    }

    void count_change(const std::string& tid, const char* cause) {
        ++sumo_changed[cause];
        ++sumo_changed_by_vtype[tid][cause];
    }

    // scenario.change_size_bin
    static const char* size_bin(double diff) {
        if (diff < 0.01) return "0-0.01_mps";
        if (diff < 0.1) return "0.01-0.1_mps";
        if (diff < 1.0) return "0.1-1_mps";
        return "over_1_mps";
    }

    // `_stop_within`
    bool stop_within(Vehicle& veh, const std::string& lane, double pos, double reach) {
        const auto nxt = libsumo::Vehicle::getStops(veh.id, 1);
        if (nxt.empty()) {
            veh.with_stops = false;
            return false;
        }
        if (libsumo::Vehicle::getStopState(veh.id) & 1) return true;   // isStopped
        const auto& st = nxt[0];
        if (st.lane == lane) return st.endPos - pos < reach;
        const double dd = libsumo::Vehicle::getDrivingDistance(veh.id, rpartition_head(st.lane),
                                                               st.endPos);
        return 0.0 <= dd && dd < reach;
    }

    // `_LaneInfo._internal_paths`
    void read_internal_paths() {
        internal_paths_read = true;
        for (const auto& lane : libsumo::Lane::getIDList()) {
            if (!lane.empty() && lane[0] == ':') continue;
            for (const auto& link : libsumo::Lane::getLinks(lane)) {
                std::string cur = link.approachedInternal;
                std::vector<std::string> seen;
                while (!cur.empty() && cur[0] == ':' &&
                       std::find(seen.begin(), seen.end(), cur) == seen.end()) {
                    seen.push_back(cur);
                    const auto nxt = libsumo::Lane::getLinks(cur);
                    cur = nxt.empty() ? std::string() : nxt[0].approachedLane;
                }
                const std::string dst = rpartition_head(link.approachedLane);
                for (const auto& c : seen) internal_paths.emplace(c, std::make_pair(lane, dst));
            }
        }
    }

    // `_LaneInfo.plain_ahead`: every link within `reach` m on the route a plain continuation.
    bool plain_ahead(const std::string& vid, const std::string& lane, double to_end,
                     double reach) {
        if (!into_read) {
            into_read = true;
            for (const auto& ln : libsumo::Lane::getIDList()) {
                if (!ln.empty() && ln[0] == ':') continue;
                for (const auto& c : libsumo::Lane::getLinks(ln)) ++into[c.approachedLane];
            }
        }
        const auto route = libsumo::Vehicle::getRoute(vid);
        int i = libsumo::Vehicle::getRouteIndex(vid);
        std::string cur = lane;
        double dist = to_end;
        while (i + 1 < static_cast<int>(route.size())) {
            const std::string key = cur + '\0' + route[i + 1];
            auto it = plain.find(key);
            if (it == plain.end()) {
                std::pair<std::string, double> step{std::string(), -1.0};
                for (const auto& c : libsumo::Lane::getLinks(cur)) {
                    if (rpartition_head(c.approachedLane) != route[i + 1]) continue;
                    const std::string& via = c.approachedInternal;
                    auto n = into.find(c.approachedLane);
                    // (a lower speed limit on the way or beyond: SUMO's own model slows for
                    // it before the junction, the model knows only the lane it is on)
                    const double limit = libsumo::Lane::getMaxSpeed(cur);
                    if (c.state == "M" && !via.empty() &&
                        libsumo::Lane::getInternalFoes(via).empty() && n != into.end() &&
                        n->second == 1 && !merge_zone(c.approachedLane) &&
                        libsumo::Lane::getMaxSpeed(via) >= limit &&
                        libsumo::Lane::getMaxSpeed(c.approachedLane) >= limit)
                        step = {c.approachedLane, facts(via).length + facts(c.approachedLane).length};
                    break;
                }
                it = plain.emplace(key, step).first;
            }
            if (it->second.second < 0.0) return false;
            dist += it->second.second;
            if (dist >= reach) return true;
            cur = it->second.first;
            ++i;
        }
        return false;
    }

    // `_LaneInfo.on_path`
    bool on_path(const std::string& vid, const std::string& lane, const std::string& leader_lane) {
        const auto route = libsumo::Vehicle::getRoute(vid);
        const int idx = libsumo::Vehicle::getRouteIndex(vid);
        auto in_ahead = [&](const std::string& e, int from) {
            for (int i = std::max(0, from); i < static_cast<int>(route.size()); ++i)
                if (route[i] == e) return true;
            return false;
        };
        if (leader_lane.empty() || leader_lane[0] != ':')
            return in_ahead(rpartition_head(leader_lane), idx);
        if (!internal_paths_read) read_internal_paths();
        auto it = internal_paths.find(leader_lane);
        if (it == internal_paths.end()) return false;
        const auto& [src, dst] = it->second;
        return in_ahead(dst, idx) && (src == lane || in_ahead(rpartition_head(src), idx + 1));
    }

    // scenario.spacing_range_at
    Range spacing_at(double v) const {
        const auto& b = d.bands;
        if (b.empty()) return d.spacing;
        if (v <= b.front().first) return b.front().second;
        if (v >= b.back().first) return b.back().second;
        size_t k = 0;
        while (k < b.size() && b[k].first <= v) ++k;   // bisect_right
        const auto& [ca, a] = b[k - 1];
        const auto& [cb, c] = b[k];
        const double t = (v - ca) / (cb - ca);
        return Range{a.low + t * (c.low - a.low), a.high + t * (c.high - a.high),
                     a.margin + t * (c.margin - a.margin)};
    }

    // scenario.limiting_input
    const char* limiting_input(double v, double lv, double sp) const {
        const char* names[3] = {"speed", "delta_v", "spacing"};
        const double xs[3] = {v, lv - v, sp};
        const Range rs[3] = {d.speed, d.delta_v, spacing_at(v)};
        const char* best = names[0];
        double best_w = 2.0;
        for (int i = 0; i < 3; ++i) {
            const double x = xs[i];
            const Range& r = rs[i];
            const double out = x < r.low ? r.low - x : x > r.high ? x - r.high : 0.0;
            const double w = out <= 0.0 ? 1.0
                             : r.margin > 0.0 ? std::max(0.0, 1.0 - out / r.margin)
                                              : 0.0;
            if (w < best_w) {
                best = names[i];
                best_w = w;
            }
        }
        return best;
    }

    void hand_back(Vehicle& veh) {
        if (!veh.commanding) return;
        libsumo::Vehicle::setSpeed(veh.id, -1);
        libsumo::Vehicle::setSpeedMode(veh.id, 31);
        if (d.twins.count(veh.type)) libsumo::Vehicle::setType(veh.id, veh.type);
        veh.commanding = false;
    }

    void step() {
        ++steps_seen;
        const long long t = steps_seen;
        const double now = libsumo::Simulation::getTime();
        for (const auto& vid : libsumo::Simulation::getDepartedIDList()) {
            ++departed;
            Vehicle& veh = vehicles[vid];
            stop_watching(veh);   // (an id used again: Python's dicts keep their keys)
            veh.id = vid;
            veh.moved = false;
            veh.type = libsumo::Vehicle::getTypeID(vid);
            if (ring) {
                auto e = edge_start.find(libsumo::Vehicle::getRoadID(vid));
                veh.start_x = (e == edge_start.end() ? 0.0 : e->second) +
                              libsumo::Vehicle::getLanePosition(vid);
            }
            if (observed_types.count(veh.type)) veh.observed = true;
            start_watching(veh);
            if (veh.in_ctrl && !libsumo::Vehicle::getStops(vid, 1).empty()) veh.with_stops = true;
            if (veh.in_ctrl) ++driven_vehicles;
        }
        std::vector<std::string> gone = libsumo::Simulation::getArrivedIDList();
        for (auto& vid : libsumo::Simulation::getStartingTeleportIDList()) gone.push_back(vid);
        arrived += libsumo::Simulation::getArrivedNumber();
        teleports += libsumo::Simulation::getStartingTeleportNumber();
        for (const auto& vid : gone) {
            Vehicle* veh = find(vid);
            if (veh == nullptr) continue;
            veh->has_last_speed = veh->has_last_lane = veh->has_edge_of = false;
            veh->cmd_step = -1;
            veh->yielding = false;
            veh->has_yield_until = false;
            veh->with_stops = false;
            stop_watching(*veh);
            if (leave_ctrl(*veh) && veh->num != 0) {
                ended.push_back(veh->num);
                veh->num = 0;
            }
        }
        std::unordered_set<std::string> teleported;
        for (const auto& vid : libsumo::Simulation::getEndingTeleportIDList()) {
            teleported.insert(vid);
            if (Vehicle* veh = find(vid)) {
                start_watching(*veh);
                if (veh->in_ctrl && !libsumo::Vehicle::getStops(vid, 1).empty())
                    veh->with_stops = true;
            }
        }
        for (const auto& c : libsumo::Simulation::getCollisions()) {
            std::string key = c.collider + '\0' + c.victim;
            if (!seen_collisions.insert(key).second) continue;
            events += "{\"collision\":{\"t_s\":";
            json_number(events, now);
            events += ",\"collider\":";
            json_string(events, c.collider);
            events += ",\"victim\":";
            json_string(events, c.victim);
            events += ",\"type\":";
            json_string(events, c.type);
            events += ",\"lane\":";
            json_string(events, c.lane);
            events += ",\"pos_m\":";
            json_number(events, c.pos);
            events += "}}\n";
            Vehicle* a = find(c.collider);
            Vehicle* b = find(c.victim);
            if ((a && a->watched) || (b && b->watched))
                log("collision at t=" + fmt_g(now) + " s: " + c.collider + " into " + c.victim +
                    " on " + c.lane + " (" + c.type + ")");
        }
        if (per_edge) {
            for (const auto& e : edges) {
                std::unordered_set<std::string> now_on;
                for (const auto& vid : libsumo::Edge::getLastStepVehicleIDs(e)) now_on.insert(vid);
                auto& before = on_edge[e];
                long long entered = 0;
                for (const auto& vid : now_on)
                    if (!before.count(vid)) ++entered;
                if (entered) count_edge(e, entered);
                before = std::move(now_on);
            }
        }
        // What each vehicle answers this step (`_Getters.read`).
        const std::vector<std::string> ids = libsumo::Vehicle::getIDList();
        if (rows.size() < ids.size()) rows.resize(ids.size());
        nrows = 0;
        for (const auto& vid : ids) {
            Vehicle* veh = find(vid);
            if (veh == nullptr) {   // in the network without a departure seen: not counted
                veh = &vehicles[vid];
                veh->id = vid;
                veh->type = libsumo::Vehicle::getTypeID(vid);
            }
            Row& r = rows[nrows];
            veh->seen_at = t;
            veh->row = nrows++;
            r.veh = veh;
            r.v = libsumo::Vehicle::getSpeed(vid);
            r.has_signals = false;
            if (veh->observed) {
                auto lead = libsumo::Vehicle::getLeader(vid, k.lookahead);
                r.leader = std::move(lead.first);
                r.gap = lead.second;
                r.allowed = libsumo::Vehicle::getAllowedSpeed(vid);
                r.lane = libsumo::Vehicle::getLaneID(vid);
                r.pos = libsumo::Vehicle::getLanePosition(vid);
                r.facts = &facts(r.lane);   // (unordered_map elements stay where they are)
                if (driving_configured) {
                    r.own = libsumo::Vehicle::getSpeedWithoutTraCI(vid);
                    if (r.facts->beside) {
                        r.signals = libsumo::Vehicle::getSignals(vid);
                        r.has_signals = true;
                    }
                }
            } else if (!per_edge) {
                r.road = libsumo::Vehicle::getRoadID(vid);
            }
            if (record) {
                r.x = ring ? libsumo::Vehicle::getDistance(vid) : libsumo::Vehicle::getPosition(vid).x;
            }
        }
        double vsum = 0.0;
        size_t nv = 0;
        for (size_t i = 0; i < nrows; ++i) {
            const Row& r = rows[i];
            Vehicle& veh = *r.veh;
            const double v = r.v;
            if (v < 0.0) continue;   // teleporting: SUMO answers an invalid value
            veh.prev_valid = veh.now_step == t - 1;
            veh.prev = veh.now;
            veh.now = v;
            veh.now_step = t;
            ++nv;
            vsum += v;
            ++vehicle_steps;
            speed_sum += v;
            if (v > k.moving_above) {
                veh.moved = true;
            } else if (v < k.stop_below && veh.moved) {
                veh.moved = false;
                ++stops;
            }
            if (!per_edge) {
                const std::string& road = veh.observed ? rpartition_head(r.lane) : r.road;
                if (!road.empty() && road[0] != ':' && (!veh.has_edge_of || veh.edge_of != road)) {
                    veh.edge_of = road;
                    veh.has_edge_of = true;
                    count_edge(road, 1);
                }
            }
            if (record) {
                samples.push_back(now);
                samples.push_back(ring ? py_mod(veh.start_x + r.x, ring_length) : r.x);
                samples.push_back(v);
            }
        }
        if (nv > 1) {
            const double mean = vsum / static_cast<double>(nv);
            double sq = 0.0;
            for (size_t i = 0; i < nrows; ++i)
                if (rows[i].v >= 0.0) sq += (rows[i].v - mean) * (rows[i].v - mean);
            speed_std_sum += std::sqrt(sq / static_cast<double>(nv));
            ++speed_std_steps;
        }
        const bool drive_now = driving_configured ? account_commands(now) : false;
        std::unordered_set<const Vehicle*> cooperating;
        if (drive_now) find_cooperating(cooperating);
        req_veh.clear();
        req_who.clear();
        req_ids.clear();
        req_has.clear();
        for (auto& c : req_cols) c.clear();
        req_names.clear();
        for (Vehicle* vp : watched) {
            Vehicle& veh = *vp;
            if (veh.seen_at != t) continue;
            const Row& r = rows[veh.row];
            if (r.v < 0.0 || !veh.observed) continue;
            const std::string& vid = veh.id;
            const double v = r.v;
            const VType& p = vtype(veh.type);
            const bool last_cmd = veh.cmd_step == t - 1;
            // measure_step
            ++observed_steps;
            const double over = v - r.allowed;
            if (over > k.speed_tolerance && !teleported.count(vid)) {
                ++speed_violations;
                if (last_cmd) ++commanded_speed_violations;
                if (over > max_over_allowed + 0.5 || speed_violations == 1)
                    log("speed above the allowed speed at t=" + fmt_g(now) + " s: " + vid + " " +
                        fmt_2f(v) + " m/s > " + fmt_2f(r.allowed) + " m/s on " + r.lane);
                if (over > max_over_allowed) max_over_allowed = over;
            }
            if (veh.has_last_speed && veh.last_speed > v) {
                const double dd = (veh.last_speed - v) / dt;
                if (dd > max_decel) max_decel = dd;
                if (dd > p.decel + 1e-6) {
                    ++emergency_brakings;
                    if (last_cmd) ++commanded_brakings;
                    if (emergency_brakings <= k.logged_events)
                        log("emergency braking at t=" + fmt_g(now) + " s: " + vid + " " + fmt_2f(dd) +
                            " m/s² > decel " + fmt_g(p.decel) + " m/s² on " + r.lane +
                            (emergency_brakings == k.logged_events
                                 ? " (further ones are counted in summary.json)"
                                 : ""));
                }
            }
            veh.last_speed = v;
            veh.has_last_speed = true;
            if (veh.has_last_lane && veh.last_lane != r.lane) {
                std::string tls;
                int link = 0;
                if (passed_red(veh.last_lane, r.lane, now, tls, link)) {
                    events += "{\"red_light\":{\"t_s\":";
                    json_number(events, now);
                    events += ",\"vehicle\":";
                    json_string(events, vid);
                    events += ",\"tls\":";
                    json_string(events, tls);
                    events += ",\"link\":" + std::to_string(link) + "}}\n";
                    log("red light passed at t=" + fmt_g(now) + " s: " + vid + " at " + tls +
                        " link " + std::to_string(link));
                }
            }
            veh.last_lane = r.lane;
            veh.has_last_lane = true;
            // SUMO answers some junction foes with a gap of -DBL_MAX: no usable leader.
            const bool has = !r.leader.empty() && r.gap > -1e6;
            const Vehicle* lveh = has ? find(r.leader) : nullptr;
            // The leader's lane: read this step where it is observed, else asked.
            auto leader_lane = [&]() -> std::string {
                return lveh && lveh->seen_at == t && lveh->observed
                           ? rows[lveh->row].lane
                           : libsumo::Vehicle::getLaneID(r.leader);
            };
            if (has) {
                const double bumper = r.gap + p.min_gap;
                if (bumper < min_gap) {
                    // Below minGap only behind a leader on this very lane (getLeader also
                    // answers vehicles merging from another path).
                    if (bumper >= p.min_gap || leader_lane() == r.lane) min_gap = bumper;
                }
            }
            const LaneFacts& f = *r.facts;
            const double to_end = f.length - r.pos;
            const bool near = f.internal || (to_end < k.free_gap && f.controlled);
            if ((!has || r.gap + p.min_gap > k.free_gap) && !near) {
                ++free_steps;
                free_speed_sum += v;
            }
            if (!drive_now || !veh.in_ctrl) continue;
            double lv, sp, ll, ldecel, la;
            if (has) {
                std::string ltid = lveh ? lveh->type : libsumo::Vehicle::getTypeID(r.leader);
                const VType& lp = vtype(ltid);
                ldecel = lp.decel;
                ll = std::isnan(d.leader_length_as) ? lp.length : d.leader_length_as;
                sp = r.gap + p.min_gap + ll;
                if (sp < 0.0) {
                    ++overlaps;
                    sp = 0.0;
                }
                lv = lveh && lveh->now_step == t ? lveh->now : libsumo::Vehicle::getSpeed(r.leader);
                // A leader braking harder than its decel right now may go on doing so.
                double lprev = 0.0;
                la = lveh && prev_speed(*lveh, t, lprev) ? (lv - lprev) / dt : 0.0;
                if (-la > ldecel) ldecel = -la;
            } else {
                lv = v;
                sp = 0.0;
                ll = d.no_leader_length;
                ldecel = p.decel;
                la = 0.0;
            }
            // Who drives this step (`_run`'s rules, in its order).
            const double vmax = v + p.accel * dt;
            const double reach = vmax * (dt + p.tau) + vmax * vmax / (2.0 * p.decel) + d.planning_margin;
            const char* who = "";
            if (f.merge) {
                who = "approach";
            } else if (veh.with_stops && stop_within(veh, r.lane, r.pos, reach)) {
                who = "approach";
            } else if (!has) {
                who = "free_road";
            } else if (cooperating.count(&veh)) {
                who = "approach";
            } else if (f.internal || (to_end < reach && !plain_ahead(vid, r.lane, to_end, reach))) {
                who = "approach";
            } else {
                const std::string ll_lane = leader_lane();
                if (ll_lane != r.lane && !on_path(vid, r.lane, ll_lane)) who = "approach";
            }
            req_who.emplace_back(who);
            if (veh.num == 0) veh.num = next_num++;
            req_veh.push_back(&veh);
            req_ids.push_back(veh.num);
            req_has.push_back(has ? 1 : 0);
            const double cols[13] = {v, lv, sp, ll, std::max(r.allowed, 1e-3), p.accel, p.decel,
                                     p.edecel, p.min_gap, p.tau, ldecel, la, stepping(veh.type)};
            for (int c = 0; c < 13; ++c) req_cols[c].push_back(cols[c]);
            req_names += vid;
            req_names += '\0';
            driven_speed_sum += v;
        }
        driven_vehicle_steps += static_cast<long long>(req_veh.size());
        max_driven = std::max(max_driven, static_cast<long long>(req_veh.size()));
    }

    double stepping(const std::string& tid) const {
        auto it = d.steppings.find(tid);
        return it == d.steppings.end() ? 0.25 : it->second;
    }

    // What SUMO did to last step's commands (`_run`: the changes by cause and size, the yield
    // rule), then the yielding vehicles the model drives again; whether the server drives now.
    bool account_commands(double now) {
        const long long t = steps_seen;
        long long made = 0;
        for (Vehicle* vp : commanded_vec) {
            Vehicle& veh = *vp;
            if (veh.cmd_step != t - 1) continue;   // gone since (Python pops it)
            ++made;
            if (veh.now_step != t) continue;        // no speed this step
            const double v = veh.now;
            const double cmd = veh.cmd;
            if (std::fabs(v - cmd) > d.command_tolerance) {
                count_change(veh.type, v < cmd ? "slower" : "faster");
                if (veh.cmd_limited) ++shares[veh.type]["server_and_sumo"];   // scenario.BOTH_CHANGED
                ++sumo_changed_by_size[size_bin(std::fabs(v - cmd))];
            }
            const Row& r = rows[veh.row];
            const double own = veh.observed ? r.own : v;
            if (0.0 <= own && own < v - vtype(veh.type).yield_tol) {
                if (!veh.yielding) yielding_vec.push_back(&veh);
                veh.yielding = true;
                veh.yield_speed = cmd;
                veh.yield_until = now + d.yield_hold;
                veh.has_yield_until = true;
            }
        }
        std::vector<Vehicle*> still;
        for (Vehicle* vp : yielding_vec) {
            Vehicle& veh = *vp;
            if (!veh.yielding) continue;
            if (veh.cmd_step != t - 1) {   // not commanded last step
                const bool has_speed = veh.now_step == t;
                const double until = veh.has_yield_until ? veh.yield_until : 0.0;
                if (!has_speed || (veh.yield_speed < veh.now - d.yield_tolerance &&
                                   now >= until - 1e-9)) {
                    veh.yielding = false;   // the model is the slower one again: it commands
                    continue;
                }
            }
            still.push_back(&veh);
        }
        yielding_vec.swap(still);
        commanded_steps += made;
        return !ctrl.empty() && driving;
    }

    // The vehicles SUMO's lane changer asks to make room: the nearest follower, on the target
    // lane, of each vehicle that blinks (`_run`).
    void find_cooperating(std::unordered_set<const Vehicle*>& out) {
        const long long t = steps_seen;
        std::unordered_map<std::string, std::vector<double>> targets;
        for (Vehicle* vp : watched) {
            if (vp->seen_at != t) continue;
            const Row& r = rows[vp->row];
            if (!r.has_signals || !(r.signals & 3)) continue;   // bit 0 right, bit 1 left
            auto p = r.lane.rfind('_');
            if (p == std::string::npos) continue;
            const int idx = std::stoi(r.lane.substr(p + 1));
            const int to = (r.signals & 1) ? idx - 1 : idx + 1;
            if (to >= 0) targets[r.lane.substr(0, p) + "_" + std::to_string(to)].push_back(r.pos);
        }
        if (targets.empty()) return;
        std::unordered_map<std::string, std::vector<std::pair<double, const Vehicle*>>> on;
        for (Vehicle* vp : watched) {
            if (vp->seen_at != t) continue;
            const Row& r = rows[vp->row];
            if (targets.count(r.lane)) on[r.lane].emplace_back(r.pos, vp);
        }
        for (const auto& [lane, where] : targets) {
            auto it = on.find(lane);
            if (it == on.end()) continue;
            auto& behind = it->second;
            // Python sorts (pos, vid) tuples: ties in position by id.
            std::sort(behind.begin(), behind.end(), [](const auto& a, const auto& b) {
                return a.first != b.first ? a.first < b.first : a.second->id < b.second->id;
            });
            for (double x : where) {
                // bisect_right(behind, (x, "\uffff")) - 1: the last one at or behind x.
                auto ub = std::upper_bound(behind.begin(), behind.end(), x,
                                           [](double val, const auto& e) { return val < e.first; });
                if (ub != behind.begin()) out.insert(std::prev(ub)->second);
            }
        }
    }

    // This step's request as a serialized platoon.v1.StepRequest, into `wire`: the columns
    // `Session.step` sends (`idm_stepping_s` only with `stepping`, the sumo-idm model's).
    void encode(const std::string& session_id, unsigned long long step_index, bool stepping) {
        wire.clear();
        if (!session_id.empty()) {
            put_tag(wire, 1, 2);
            put_varint(wire, session_id.size());
            wire += session_id;
        }
        if (step_index) {
            put_tag(wire, 2, 0);
            put_varint(wire, step_index);
        }
        put_varints(wire, 3, req_ids);
        for (int c = 0; c < 4; ++c) put_doubles(wire, 4 + c, req_cols[c]);   // v lv s ll
        put_varints(wire, 8, req_has);
        put_varints(wire, 9, ended);
        for (int c = 4; c < 11; ++c) put_doubles(wire, 6 + c, req_cols[c]);  // allowed … ldecel
        if (stepping) put_doubles(wire, 20, req_cols[12]);
        put_doubles(wire, 21, req_cols[11]);                                  // laccel
    }

    // The server's serialized answer to this step's request, read and checked against it
    // (BadAnswer before anything is applied).
    Answer read_answer(const unsigned char* buf, long long len) const {
        Answer a = parse_answer(buf, len);
        const size_t n = req_veh.size();
        auto fits = [&](size_t k, const char* what, bool may_be_empty) {
            if (k != n && !(may_be_empty && k == 0))
                throw BadAnswer("the answer has " + std::to_string(k) + " " + what + " for " +
                                std::to_string(n) + " vehicles");
        };
        fits(a.acceleration.size(), "acceleration_mps2", false);
        fits(a.limited.size(), "limited", true);
        fits(a.model_weight.size(), "model_weight", true);
        if (a.limited.empty()) a.limited.assign(n, 0);
        return a;
    }

    // The server's answer for this step's request (`_run`'s applying loop).
    void apply(const double* acc, const double* weight, const unsigned char* limited) {
        const long long t = steps_seen;
        commanded_vec.clear();
        for (size_t i = 0; i < req_veh.size(); ++i) {
            Vehicle& veh = *req_veh[i];
            const double v = req_cols[0][i], lv = req_cols[1][i];
            const double w = weight ? weight[i] : 1.0;
            const std::string& sumo_drives = req_who[i];
            std::string share = !sumo_drives.empty() ? sumo_drives
                                : w >= 1.0           ? "learned"
                                : w <= 0.0           ? "out_of_domain"
                                                     : "blended";
            // The spacing the model sees: every leader as a car of the model's reference
            // length at its true bumper gap.
            const double sp = req_cols[2][i] - req_cols[3][i] + d.no_leader_length;
            // Beyond the model's interaction range at this speed: a free road.
            bool far = false;
            if (share == "out_of_domain" && d.has_domain) {
                const Range r = spacing_at(v);
                far = sp > r.high + r.margin;
            }
            if (far) share = "free_road";
            auto& counts = shares[veh.type];
            if (counts.empty())   // a vType's first step: every share present (dict.fromkeys)
                for (const char* s0 : {"learned", "blended", "out_of_domain", "free_road", "approach"})
                    counts.emplace(s0, 0);
            ++counts[share];
            if (far && sp <= d.reach_m) ++counts["free_road:far_leader"];   // scenario.FAR_LEADER
            if (d.has_domain && (share == "blended" || share == "out_of_domain"))
                ++counts[share + ":" + limiting_input(v, lv, sp)];
            if (!sumo_drives.empty()) {
                veh.yielding = false;
                hand_back(veh);
                continue;
            }
            if (limited[i]) {
                ++server_limited;
                ++counts["server_limited"];
            }
            const double nv = std::max(0.0, v + acc[i] * dt);
            if (veh.yielding) {
                // SUMO's own (lane-change) speed is the lower: it drives this step.
                veh.yield_speed = nv;
                count_change(veh.type, "yield");
                if (limited[i]) ++counts["server_and_sumo"];
                ++commanded_steps;
                hand_back(veh);
                continue;
            }
            if (!veh.commanding) {
                libsumo::Vehicle::setSpeedMode(veh.id, d.speed_mode);
                auto tw = d.twins.find(veh.type);
                if (tw != d.twins.end()) libsumo::Vehicle::setType(veh.id, tw->second);
            }
            libsumo::Vehicle::setSpeed(veh.id, nv);
            if (!veh.commanding) commanding_vec.push_back(&veh);
            veh.commanding = true;
            veh.cmd = nv;
            veh.cmd_limited = limited[i] != 0;
            veh.cmd_step = t;
            commanded_vec.push_back(&veh);
        }
        // `for name in set(driver.commanding) - ctrl.keys(): discard`
        std::vector<Vehicle*> keep;
        for (Vehicle* vp : commanding_vec) {
            if (!vp->commanding) continue;
            if (!vp->in_ctrl) {
                vp->commanding = false;
                continue;
            }
            keep.push_back(vp);
        }
        commanding_vec.swap(keep);
        ended.clear();
    }

    // The server is lost (`on_server_loss="sumo"`): Python has handed every driven vehicle back
    // (speed -1, speed mode 31); twins get their vType back, and nothing is driven from now on.
    void lost() {
        for (Vehicle* vp : ctrl) {
            if (d.twins.count(vp->type)) libsumo::Vehicle::setType(vp->id, vp->type);
            vp->in_ctrl = false;
        }
        ctrl.clear();
        for (Vehicle* vp : commanded_vec) vp->cmd_step = -1;
        commanded_vec.clear();
        for (Vehicle* vp : yielding_vec) vp->yielding = false;
        yielding_vec.clear();
        for (Vehicle* vp : commanding_vec) vp->commanding = false;
        commanding_vec.clear();
        driving = false;
    }

    std::string results() const {
        std::string out = "{";
        auto num = [&](const char* name, double x, bool first = false) {
            if (!first) out += ',';
            out += '"';
            out += name;
            out += "\":";
            json_number(out, x);
        };
        auto cnt = [&](const char* name, long long x) {
            out += ",\"";
            out += name;
            out += "\":" + std::to_string(x);
        };
        num("speed_sum", speed_sum, true);
        num("speed_std_sum", speed_std_sum);
        num("max_over_allowed", max_over_allowed);
        num("max_decel", max_decel);
        num("min_gap", min_gap);   // null: no gap seen (Python's inf)
        num("free_speed_sum", free_speed_sum);
        cnt("departed", departed);
        cnt("arrived", arrived);
        cnt("teleports", teleports);
        cnt("vehicle_steps", vehicle_steps);
        cnt("stops", stops);
        cnt("observed_steps", observed_steps);
        cnt("speed_violations", speed_violations);
        cnt("emergency_brakings", emergency_brakings);
        cnt("free_steps", free_steps);
        cnt("speed_std_steps", speed_std_steps);
        num("driven_speed_sum", driven_speed_sum);
        cnt("driven_vehicles", driven_vehicles);
        cnt("driven_vehicle_steps", driven_vehicle_steps);
        cnt("max_driven", max_driven);
        cnt("commanded_steps", commanded_steps);
        cnt("server_limited", server_limited);
        cnt("commanded_speed_violations", commanded_speed_violations);
        cnt("commanded_brakings", commanded_brakings);
        cnt("overlaps", overlaps);
        using Counts = std::unordered_map<std::string, long long>;
        auto object = [](std::string& o, const Counts& m) {
            o += '{';
            bool first = true;
            for (const auto& [key, n] : m) {
                if (!first) o += ',';
                first = false;
                json_string(o, key);
                o += ':' + std::to_string(n);
            }
            o += '}';
        };
        auto counts = [&](const char* name, const Counts& m) {
            out += ",\"";
            out += name;
            out += "\":";
            object(out, m);
        };
        auto nested = [&](const char* name, const std::unordered_map<std::string, Counts>& m) {
            out += ",\"";
            out += name;
            out += "\":{";
            bool first = true;
            for (const auto& [key, inner] : m) {
                if (!first) out += ',';
                first = false;
                json_string(out, key);
                out += ':';
                object(out, inner);
            }
            out += '}';
        };
        counts("sumo_changed", sumo_changed);
        counts("sumo_changed_by_size", sumo_changed_by_size);
        nested("sumo_changed_by_vtype", sumo_changed_by_vtype);
        nested("shares", shares);
        out += ",\"edge_entries\":[";
        for (size_t i = 0; i < edge_order.size(); ++i) {
            if (i) out += ',';
            out += '[';
            json_string(out, edge_order[i]);
            out += ',' + std::to_string(edge_entries.at(edge_order[i])) + ']';
        }
        out += "]}";
        return out;
    }
};

std::vector<std::string> split_nul(const char* buf, long long len) {
    std::vector<std::string> out;
    if (!buf) return out;
    long long start = 0;
    for (long long i = 0; i < len; ++i) {
        if (buf[i] == '\0') {
            out.emplace_back(buf + start, buf + i);
            start = i + 1;
        }
    }
    return out;
}

thread_local std::string last_error;
thread_local std::string returned;   // the storage behind the last string returned

template <class F>
int guarded(Observer* o, F&& f) {
    try {
        f();
        return 0;
    } catch (const std::exception& e) {
        (o ? o->error : last_error) = e.what();
        return -1;
    } catch (...) {
        (o ? o->error : last_error) = "unknown C++ exception";
        return -1;
    }
}

}  // namespace

extern "C" {

// A new observer; `observed_types` and `edges` NUL-separated (`edges`: the normal edges, for the
// per-edge flow count), `ring_edges`/`ring_offsets`: where each edge of a ring road starts.
void* obs_new(int record, int ring, int per_edge, double dt, double lookahead, double free_gap,
              double stop_below, double moving_above, double speed_tolerance, int logged_events,
              const char* observed_types, long long observed_len, const char* edges,
              long long edges_len, const char* ring_edges, long long ring_edges_len,
              const double* ring_offsets, double ring_length) {
    Observer* o = nullptr;
    int rc = guarded(nullptr, [&] {
        o = new Observer();
        o->k = Constants{lookahead, free_gap, stop_below, moving_above, speed_tolerance,
                         logged_events};
        o->record = record != 0;
        o->ring = ring != 0;
        o->per_edge = per_edge != 0;
        o->dt = dt;
        for (auto& t : split_nul(observed_types, observed_len)) o->observed_types.insert(t);
        o->edges = split_nul(edges, edges_len);
        for (const auto& e : o->edges) o->on_edge[e];
        auto re = split_nul(ring_edges, ring_edges_len);
        for (size_t i = 0; i < re.size(); ++i) o->edge_start[re[i]] = ring_offsets[i];
        o->ring_length = ring_length;
        for (const auto& tls : libsumo::TrafficLight::getIDList()) {
            const auto groups = libsumo::TrafficLight::getControlledLinks(tls);
            for (size_t k = 0; k < groups.size(); ++k) {
                for (const auto& l : groups[k]) {
                    auto& v = o->links[l.fromLane];
                    v.emplace_back(l.viaLane.empty() ? l.toLane : l.viaLane, tls, static_cast<int>(k));
                    if (!l.viaLane.empty()) v.emplace_back(l.toLane, tls, static_cast<int>(k));
                }
            }
        }
    });
    if (rc != 0) {
        delete o;
        return nullptr;
    }
    return o;
}

void obs_free(void* o) { delete static_cast<Observer*>(o); }

// One simulation step's measures (after simulationStep): 0, or -1 (see obs_error).
int obs_step(void* p) {
    auto* o = static_cast<Observer*>(p);
    return guarded(o, [&] { o->step(); });
}

// The JSON lines of this step's events (collisions, red lights, log lines), and clears them.
const char* obs_take_events(void* p) {
    auto* o = static_cast<Observer*>(p);
    returned.swap(o->events);
    o->events.clear();
    return returned.c_str();
}

const char* obs_error(void* p) {
    return p ? static_cast<Observer*>(p)->error.c_str() : last_error.c_str();
}

// The results as one JSON object (see Observer::results).
const char* obs_results(void* p) {
    returned = static_cast<Observer*>(p)->results();
    return returned.c_str();
}

long long obs_sample_count(void* p) {
    return static_cast<long long>(static_cast<Observer*>(p)->samples.size() / 3);
}

// Copies the (t, x, v) samples into `out` (3 × obs_sample_count doubles).
void obs_samples(void* p, double* out) {
    const auto& s = static_cast<Observer*>(p)->samples;
    for (size_t i = 0; i < s.size(); ++i) out[i] = s[i];
}

// Driving: the server commands the vehicles of `driven` (NUL-separated vTypes). `twins`:
// NUL-separated pairs vType, twin; `dawdling`: NUL-separated pairs vType, "1"/"0" (its model
// dawdles); `steppings`: NUL-separated pairs vType, IDM stepping s (send_steppings: the column
// is sent); `domain`: speed, Δv, spacing (low, high, margin each) then the bands' (speed, low,
// high, margin), `nbands` of them (has_domain 0: none); `params`: reach_m, no_leader_length,
// leader_length_as (NaN: none), command_tolerance, yield_tolerance, yield_hold, planning_margin.
int obs_drive(void* p, const char* driven, long long driven_len, const char* twins,
              long long twins_len, const char* dawdling, long long dawdling_len,
              int default_dawdles, const char* steppings, long long steppings_len,
              int send_steppings, int has_domain, const double* domain, int nbands,
              const double* params, int speed_mode) {
    auto* o = static_cast<Observer*>(p);
    return guarded(o, [&] {
        auto& d = o->d;
        for (auto& t : split_nul(driven, driven_len)) d.driven_types.insert(t);
        auto tw = split_nul(twins, twins_len);
        for (size_t i = 0; i + 1 < tw.size(); i += 2) d.twins[tw[i]] = tw[i + 1];
        auto dw = split_nul(dawdling, dawdling_len);
        for (size_t i = 0; i + 1 < dw.size(); i += 2) d.dawdles[dw[i]] = dw[i + 1] == "1";
        d.default_dawdles = default_dawdles != 0;
        auto st = split_nul(steppings, steppings_len);
        for (size_t i = 0; i + 1 < st.size(); i += 2) d.steppings[st[i]] = std::stod(st[i + 1]);
        d.send_steppings = send_steppings != 0;
        d.has_domain = has_domain != 0;
        if (d.has_domain) {
            d.speed = {domain[0], domain[1], domain[2]};
            d.delta_v = {domain[3], domain[4], domain[5]};
            d.spacing = {domain[6], domain[7], domain[8]};
            for (int b = 0; b < nbands; ++b) {
                const double* x = domain + 9 + 4 * b;
                d.bands.emplace_back(x[0], Observer::Range{x[1], x[2], x[3]});
            }
        }
        d.reach_m = params[0];
        d.no_leader_length = params[1];
        d.leader_length_as = params[2];
        d.command_tolerance = params[3];
        d.yield_tolerance = params[4];
        d.yield_hold = params[5];
        d.planning_margin = params[6];
        d.speed_mode = speed_mode;
        o->driving_configured = true;
        o->driving = true;
    });
}

// This step's request (after obs_step): its size; the columns by index (0 v, 1 lv, 2 s, 3 ll,
// 4 allowed, 5 accel, 6 decel, 7 edecel, 8 min gap, 9 tau, 10 leader decel, 11 leader accel,
// 12 IDM stepping), the proto ids, has_leader, the SUMO ids (NUL-separated), the ended ids.
long long obs_req_size(void* p) { return static_cast<long long>(static_cast<Observer*>(p)->req_veh.size()); }
const double* obs_req_col(void* p, int k) { return static_cast<Observer*>(p)->req_cols[k].data(); }
const unsigned long long* obs_req_ids(void* p) { return static_cast<Observer*>(p)->req_ids.data(); }
const unsigned char* obs_req_has(void* p) { return static_cast<Observer*>(p)->req_has.data(); }
const char* obs_req_names(void* p, long long* len) {
    auto* o = static_cast<Observer*>(p);
    *len = static_cast<long long>(o->req_names.size());
    return o->req_names.data();
}
long long obs_ended_size(void* p) { return static_cast<long long>(static_cast<Observer*>(p)->ended.size()); }
const unsigned long long* obs_ended(void* p) { return static_cast<Observer*>(p)->ended.data(); }
// Whether the server drives this step (driven vehicles in the network, the server not lost).
int obs_drive_now(void* p) {
    auto* o = static_cast<Observer*>(p);
    return o->driving && !o->ctrl.empty() ? 1 : 0;
}

// This step's request serialized as a platoon.v1.StepRequest (after obs_step; `stepping`: with
// the idm_stepping_s column); its length in `len`.
const char* obs_req_encode(void* p, const char* session_id, long long session_id_len,
                           unsigned long long step_index, int stepping, long long* len) {
    auto* o = static_cast<Observer*>(p);
    o->encode(std::string(session_id, session_id_len), step_index, stepping != 0);
    *len = static_cast<long long>(o->wire.size());
    return o->wire.data();
}

// The server's serialized answer (platoon.v1.StepResponse) to this step's request, applied:
// 0; -2 when it is malformed or does not fit the request (nothing applied; obs_error says
// why); -1 on a SUMO error. `counts`: step_index, the limited answers, out_of_domain,
// emergency_braking, new_vehicles, ended_freed.
int obs_apply_answer(void* p, const char* buf, long long len, long long* counts) {
    auto* o = static_cast<Observer*>(p);
    Answer a;
    try {
        a = o->read_answer(reinterpret_cast<const unsigned char*>(buf), len);
    } catch (const BadAnswer& e) {
        o->error = e.what();
        return -2;
    }
    long long limited = 0;
    for (unsigned char x : a.limited) limited += x;
    const long long out[6] = {static_cast<long long>(a.step_index), limited,
                              static_cast<long long>(a.out_of_domain),
                              static_cast<long long>(a.emergency_braking),
                              static_cast<long long>(a.new_vehicles),
                              static_cast<long long>(a.ended_freed)};
    std::copy(out, out + 6, counts);
    return guarded(o, [&] {
        o->apply(a.acceleration.data(), a.model_weight.empty() ? nullptr : a.model_weight.data(),
                 a.limited.data());
    });
}

// The driven vehicles now in the network (NUL-separated), for handing them back.
const char* obs_ctrl_names(void* p, long long* len) {
    auto* o = static_cast<Observer*>(p);
    returned.clear();
    for (const Vehicle* v : o->ctrl) {
        returned += v->id;
        returned += '\0';
    }
    *len = static_cast<long long>(returned.size());
    return returned.data();
}

int obs_lost(void* p) {
    auto* o = static_cast<Observer*>(p);
    return guarded(o, [&] { o->lost(); });
}

// Whether `vid` is a vehicle of an observed vType now in the network.
int obs_watched(void* p, const char* vid) {
    const Vehicle* v = static_cast<Observer*>(p)->find(vid);
    return v && v->watched ? 1 : 0;
}

}  // extern "C"
