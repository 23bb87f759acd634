// cpp_tracker: a C++ whole-body tracker stand-in on walkgen-client. It follows the walking
// references with a LIPM like the fake robot's ideal plant: on each reference it integrates
// its CoM over the control period under the referenced CoP (moving linearly from the
// previous reference's CoP to this one's), publishes the result as its CoM state (stamped
// with the time it is valid at), and prints what it tracks once a second. At the end it prints
// a summary line: references, sequence gaps, states published, references computed from its
// own states, the CoM reached, and the latency from the daemon's publish (stamp_ns) to the
// take.
//
//   cpp_tracker [--domain D] [--ipc-root DIR] [--count N] [--timeout-s S] [--no-state]
//               [--latency-out FILE]
//
// --count 0 (the default) runs until SIGINT/SIGTERM; --no-state only reads (to measure the
// latency next to another tracker, following the references without integrating);
// --latency-out writes one latency per line, ns.
// SPDX-License-Identifier: MIT OR Apache-2.0

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "walkgen.hpp"

namespace {

volatile std::sig_atomic_t stop_requested = 0;
void on_signal(int) { stop_requested = 1; }

struct Args {
    walkgen::Client::Options options;
    long count = 0;
    double timeout_s = 5.0;
    bool publish_state = true;
    std::string latency_out;
};

Args parse(int argc, char **argv) {
    Args a;
    for (int i = 1; i < argc; ++i) {
        std::string arg = argv[i];
        auto value = [&]() -> std::string {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "cpp_tracker: %s needs a value\n", arg.c_str());
                std::exit(2);
            }
            return argv[++i];
        };
        if (arg == "--domain") a.options.domain = value();
        else if (arg == "--ipc-root") a.options.root_path = value();
        else if (arg == "--count") a.count = std::stol(value());
        else if (arg == "--timeout-s") a.timeout_s = std::stod(value());
        else if (arg == "--no-state") a.publish_state = false;
        else if (arg == "--latency-out") a.latency_out = value();
        else {
            std::fprintf(stderr, "cpp_tracker: unknown argument %s\n", arg.c_str());
            std::exit(2);
        }
    }
    a.options.ports = a.publish_state ? WALKGEN_PORTS_TRACKER
                                      : (WALKGEN_PORT_REFERENCE | WALKGEN_PORT_ROBOT);
    return a;
}

// One horizontal axis of the LIPM x'' = w^2 (x - p), with the CoP p moving linearly from p0
// to p1 over dt: exact, since e = x - p obeys e'' = w^2 e.
void lipm_step(double &x, double &v, double w, double p0, double p1, double dt) {
    const double s = (p1 - p0) / dt;
    const double e = x - p0, de = v - s;
    const double c = std::cosh(w * dt), sh = std::sinh(w * dt);
    x = p1 + e * c + de / w * sh;
    v = s + e * w * sh + de * c;
}

double percentile_us(std::vector<uint64_t> sorted_ns, double p) {
    if (sorted_ns.empty()) return 0.0;
    std::sort(sorted_ns.begin(), sorted_ns.end());
    size_t rank = static_cast<size_t>(std::ceil(p * sorted_ns.size()));
    return sorted_ns[std::min(sorted_ns.size(), std::max<size_t>(rank, 1)) - 1] / 1e3;
}

int fail(const char *what, const walkgen::Error &e) {
    std::fprintf(stderr, "cpp_tracker: %s: %s: %s\n", what, e.name(), e.message.c_str());
    return 1;
}

}  // namespace

int main(int argc, char **argv) {
    const Args args = parse(argc, argv);
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    const auto wait = std::chrono::milliseconds(100);

    auto opened = walkgen::Client::open(args.options);
    if (!opened) return fail("open", opened.error());
    walkgen::Client client = std::move(*opened);

    // The robot's LIPM constants and period come with the daemon's status (10 Hz).
    walkgen::RobotDescription robot{};
    for (uint64_t start = walkgen::monotonic_now_ns();;) {
        auto got = client.take_robot();
        if (!got) return fail("robot", got.error());
        if (*got) {
            robot = **got;
            break;
        }
        if (stop_requested || walkgen::monotonic_now_ns() - start > args.timeout_s * 1e9) {
            std::fprintf(stderr, "cpp_tracker: no robot description within %.1f s\n",
                         args.timeout_s);
            return 1;
        }
        auto r = client.wait_reference(wait);
        if (!r) return fail("reference", r.error());
    }
    const double w = std::sqrt(robot.gravity_m_s2 / robot.com_height_m);
    const double dt = robot.control_period_s;
    std::printf("cpp_tracker: robot g %.3f m/s^2, h %.3f m, period %.4f s\n", robot.gravity_m_s2,
                robot.com_height_m, dt);

    std::vector<uint64_t> latency_ns;
    latency_ns.reserve(args.count > 0 ? args.count : 1 << 20);
    double x[2] = {0, 0}, v[2] = {0, 0}, cop[2] = {0, 0};
    uint64_t last_seq = 0, last_tick = 0, gaps = 0, max_gap = 0, published = 0, own = 0;
    long references = 0;
    uint64_t last_reference_ns = walkgen::monotonic_now_ns();
    walkgen::WalkingReference r{};

    while (!stop_requested && (args.count == 0 || references < args.count)) {
        auto got = client.wait_reference(wait);
        if (!got) return fail("reference", got.error());
        const uint64_t now = walkgen::monotonic_now_ns();
        if (!*got) {
            if (now - last_reference_ns > args.timeout_s * 1e9) {
                std::fprintf(stderr, "cpp_tracker: no reference for %.1f s\n", args.timeout_s);
                return 1;
            }
            continue;
        }
        r = **got;
        last_reference_ns = now;
        latency_ns.push_back(now - r.stamp_ns);
        if (references > 0 && r.seq != last_seq + 1) {
            gaps += r.seq - last_seq - 1;
            max_gap = std::max(max_gap, r.seq - last_seq - 1);
        }
        if (references == 0 || !args.publish_state) {
            // Start where the plan is; without publishing nobody closes the loop, so the
            // unstable LIPM is not integrated open loop: it is the reference.
            for (int i = 0; i < 2; ++i) {
                x[i] = r.com_position_m[i];
                v[i] = r.com_velocity_m_s[i];
                cop[i] = r.cop_m[i];
            }
        } else {
            const double period = (r.tick - last_tick) * dt;
            for (int i = 0; i < 2; ++i) {
                lipm_step(x[i], v[i], w, cop[i], r.cop_m[i], period);
                cop[i] = r.cop_m[i];
            }
        }
        last_seq = r.seq;
        last_tick = r.tick;
        ++references;
        if (r.state_seq != 0 && r.state_seq <= published &&
            !(r.flags & WALKGEN_REFERENCE_FROM_MODEL))
            ++own;
        if (args.publish_state) {
            walkgen::ComState s{};
            s.flags = WALKGEN_COM_STATE_VALID;
            s.seq = ++published;
            s.stamp_ns = r.stamp_ns + static_cast<uint64_t>(std::llround(dt * 1e9));
            for (int i = 0; i < 2; ++i) {
                s.position_m[i] = x[i];
                s.velocity_m_s[i] = v[i];
                s.acceleration_m_s2[i] = w * w * (x[i] - cop[i]);
            }
            s.position_m[2] = robot.com_height_m;
            auto sent = client.publish(s);
            if (!sent) return fail("publish", sent.error());
        }
        if (references % 200 == 0)
            std::printf("seq %llu phase %u support %u steps %u: CoM (%.3f, %.3f) ref (%.3f, "
                        "%.3f) CoP (%.3f, %.3f)\n",
                        (unsigned long long)r.seq, r.phase, r.support, r.step_index, x[0], x[1],
                        r.com_position_m[0], r.com_position_m[1], r.cop_m[0], r.cop_m[1]);
    }

    std::printf("summary references=%ld gaps=%llu max_gap=%llu published=%llu from_own_state=%llu "
                "com_x_m=%.4f com_y_m=%.4f steps=%u latency_us_p50=%.1f latency_us_p99=%.1f "
                "latency_us_max=%.1f\n",
                references, (unsigned long long)gaps, (unsigned long long)max_gap,
                (unsigned long long)published, (unsigned long long)own, x[0], x[1],
                r.step_index, percentile_us(latency_ns, 0.5), percentile_us(latency_ns, 0.99),
                percentile_us(latency_ns, 1.0));
    if (!args.latency_out.empty()) {
        FILE *f = std::fopen(args.latency_out.c_str(), "w");
        if (!f) {
            std::perror("cpp_tracker: latency-out");
            return 1;
        }
        for (uint64_t ns : latency_ns) std::fprintf(f, "%llu\n", (unsigned long long)ns);
        std::fclose(f);
    }
    return 0;
}
