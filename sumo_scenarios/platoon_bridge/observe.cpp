// The measures of a `--sumo-only` run (SUMO drives every vehicle; the bridge only observes), in
// compiled code over libsumo's C++ API, inside the Python process that runs the simulation.
//
// Why: in Python the observer's per-vehicle reads and measures cost 1.3–2.7× SUMO alone on a
// city network (issue 18 asks 1.5× at most); the same five reads in C++ cost a tenth of that.
// What: exactly the measures of `sumo_rules._run` for a run without a server (the Python loop is
// the reference; `tests/test_units.py` checks that both give the same summary), one call per
// simulation step. How it meets the simulation: the module is linked against the `_libsumo`
// extension that Python has already loaded (`observe.py` builds it), so its libsumo:: calls act
// on the same simulation as the Python ones.
//
// Interface: plain C (ctypes). Strings in and out are UTF-8; lists of strings are NUL-separated.
// Every libsumo exception is caught at the boundary: a call returns -1 and `obs_error` says why.

#include <libsumo/Edge.h>
#include <libsumo/Lane.h>
#include <libsumo/Simulation.h>
#include <libsumo/TrafficLight.h>
#include <libsumo/Vehicle.h>
#include <libsumo/VehicleType.h>

#include <cmath>
#include <cstdio>
#include <exception>
#include <list>
#include <tuple>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <utility>
#include <vector>

namespace {

// The constants of scenario.py (passed in by observe.py so that there is one source of each).
struct Constants {
    double lookahead, free_gap, stop_below, moving_above, speed_tolerance;
    int logged_events;
};

struct LaneFacts {
    double length;
    bool internal, controlled, merge;
};

struct VType {
    double decel, min_gap;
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
        double gap = 0.0, allowed = 0.0, pos = 0.0;
    };
    std::vector<Row> rows;
    size_t nrows = 0;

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
            VType p{libsumo::VehicleType::getDecel(tid), libsumo::VehicleType::getMinGap(tid)};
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

    const LaneFacts& facts(const std::string& lane) {
        auto it = lane_facts.find(lane);
        if (it == lane_facts.end()) {
            LaneFacts f{libsumo::Lane::getLength(lane), !lane.empty() && lane[0] == ':',
                        yields(lane) || links.count(lane) != 0, merge_zone(lane)};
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
    }

    void stop_watching(Vehicle& veh) {
        if (veh.watched) {
            watched.erase(veh.in_watched);
            veh.watched = false;
        }
    }

    void step() {
        ++steps_seen;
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
        }
        std::vector<std::string> gone = libsumo::Simulation::getArrivedIDList();
        for (auto& vid : libsumo::Simulation::getStartingTeleportIDList()) gone.push_back(vid);
        arrived += libsumo::Simulation::getArrivedNumber();
        teleports += libsumo::Simulation::getStartingTeleportNumber();
        for (const auto& vid : gone) {
            Vehicle* veh = find(vid);
            if (veh == nullptr) continue;
            veh->has_last_speed = veh->has_last_lane = veh->has_edge_of = false;
            stop_watching(*veh);
        }
        std::unordered_set<std::string> teleported;
        for (const auto& vid : libsumo::Simulation::getEndingTeleportIDList()) {
            teleported.insert(vid);
            if (Vehicle* veh = find(vid)) start_watching(*veh);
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
            veh->seen_at = steps_seen;
            veh->row = nrows++;
            r.veh = veh;
            r.v = libsumo::Vehicle::getSpeed(vid);
            if (veh->observed) {
                auto lead = libsumo::Vehicle::getLeader(vid, k.lookahead);
                r.leader = std::move(lead.first);
                r.gap = lead.second;
                r.allowed = libsumo::Vehicle::getAllowedSpeed(vid);
                r.lane = libsumo::Vehicle::getLaneID(vid);
                r.pos = libsumo::Vehicle::getLanePosition(vid);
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
        for (Vehicle* vp : watched) {
            Vehicle& veh = *vp;
            if (veh.seen_at != steps_seen) continue;
            const Row& r = rows[veh.row];
            if (r.v < 0.0 || !veh.observed) continue;
            const std::string& vid = veh.id;
            const double v = r.v;
            const VType& p = vtype(veh.type);
            // measure_step
            ++observed_steps;
            const double over = v - r.allowed;
            if (over > k.speed_tolerance && !teleported.count(vid)) {
                ++speed_violations;
                if (over > max_over_allowed + 0.5 || speed_violations == 1)
                    log("speed above the allowed speed at t=" + fmt_g(now) + " s: " + vid + " " +
                        fmt_2f(v) + " m/s > " + fmt_2f(r.allowed) + " m/s on " + r.lane);
                if (over > max_over_allowed) max_over_allowed = over;
            }
            if (veh.has_last_speed && veh.last_speed > v) {
                const double d = (veh.last_speed - v) / dt;
                if (d > max_decel) max_decel = d;
                if (d > p.decel + 1e-6) {
                    ++emergency_brakings;
                    if (emergency_brakings <= k.logged_events)
                        log("emergency braking at t=" + fmt_g(now) + " s: " + vid + " " + fmt_2f(d) +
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
            if (has) {
                const double bumper = r.gap + p.min_gap;
                if (bumper < min_gap) {
                    bool counts = bumper >= p.min_gap;
                    if (!counts) {
                        // Behind a leader on this very lane only (getLeader also answers
                        // vehicles merging from another path).
                        const Vehicle* l = find(r.leader);
                        counts = (l && l->seen_at == steps_seen && l->observed
                                      ? rows[l->row].lane
                                      : libsumo::Vehicle::getLaneID(r.leader)) == r.lane;
                    }
                    if (counts) min_gap = bumper;
                }
            }
            const LaneFacts& f = facts(r.lane);
            const double to_end = f.length - r.pos;
            const bool near = f.internal || (to_end < k.free_gap && f.controlled);
            if ((!has || r.gap + p.min_gap > k.free_gap) && !near) {
                ++free_steps;
                free_speed_sum += v;
            }
        }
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

// Whether `vid` is a vehicle of an observed vType now in the network.
int obs_watched(void* p, const char* vid) {
    const Vehicle* v = static_cast<Observer*>(p)->find(vid);
    return v && v->watched ? 1 : 0;
}

}  // extern "C"
