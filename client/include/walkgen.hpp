// walkgen.hpp: a thin header-only C++17 wrapper over walkgen.h (walkgen-client): an RAII
// client, std::optional for "nothing new", and an expected-like Result for failures. It adds
// no state and no allocation to the C calls (an Error copies its message, on failure only).
// SPDX-License-Identifier: MIT OR Apache-2.0
#ifndef WALKGEN_HPP
#define WALKGEN_HPP

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <variant>

#include "walkgen.h"

namespace walkgen {

using VelocityCommand = WalkgenVelocityCommand;
using ComState = WalkgenComState;
using FootReference = WalkgenFootReference;
using PlannedFootstep = WalkgenPlannedFootstep;
using WalkingReference = WalkgenWalkingReference;
using RobotDescription = WalkgenRobotDescription;
using WindowStats = WalkgenWindowStats;
using DaemonStatus = WalkgenDaemonStatus;
using Foothold = WalkgenFoothold;
using FootstepPlan = WalkgenFootstepPlan;
using GoalPose = WalkgenGoalPose;

/// A failed call: its WALKGEN_ERR_* code and the library's message.
struct Error {
    int32_t code;
    std::string message;

    /// The code's name ("WALKGEN_ERR_SERVICE").
    const char *name() const noexcept { return walkgen_error_name(code); }

    /// The error of `code`, with the message of the last failure on this thread.
    static Error of(int32_t code) {
        std::string text(walkgen_last_error_message(nullptr, 0), '\0');
        walkgen_last_error_message(text.data(), text.size() + 1);
        return Error{code, std::move(text)};
    }
};

/// A value or an Error (std::expected-like).
template <class T>
class Result {
public:
    Result(T value) : v_(std::move(value)) {}
    Result(Error error) : v_(std::move(error)) {}

    bool ok() const noexcept { return std::holds_alternative<T>(v_); }
    explicit operator bool() const noexcept { return ok(); }
    /// The value; throws std::bad_variant_access on an error.
    T &value() & { return std::get<T>(v_); }
    const T &value() const & { return std::get<T>(v_); }
    T &&value() && { return std::get<T>(std::move(v_)); }
    T &operator*() & { return value(); }
    const T &operator*() const & { return value(); }
    T *operator->() { return &value(); }
    const T *operator->() const { return &value(); }
    /// The error; throws std::bad_variant_access on a value.
    const Error &error() const { return std::get<Error>(v_); }

private:
    std::variant<T, Error> v_;
};

/// The outcome of a call without a value.
using Status = Result<std::monostate>;

/// CLOCK_MONOTONIC now, ns: the clock of every stamp_ns.
inline uint64_t monotonic_now_ns() noexcept { return walkgen_monotonic_now_ns(); }

/// An open walkgen client (RAII: closed on destruction). Move-only; use it from the thread
/// that opened it.
class Client {
public:
    /// Where to connect and which ports to open. Empty strings keep the defaults ("iox2_",
    /// the iceoryx2 root path, "walkgen").
    struct Options {
        std::string domain;
        std::string root_path;
        std::string service_prefix;
        uint32_t ports = WALKGEN_PORTS_TRACKER;
    };

    static Result<Client> open(const Options &options) {
        auto c_str = [](const std::string &s) { return s.empty() ? nullptr : s.c_str(); };
        WalkgenClient *handle = nullptr;
        int32_t code = walkgen_open(c_str(options.domain), c_str(options.root_path),
                                    c_str(options.service_prefix), options.ports, &handle);
        if (code != WALKGEN_OK) return Error::of(code);
        return Client(handle);
    }

    Client(Client &&other) noexcept : handle_(std::exchange(other.handle_, nullptr)) {}
    Client &operator=(Client &&other) noexcept {
        if (this != &other) {
            walkgen_close(handle_);
            handle_ = std::exchange(other.handle_, nullptr);
        }
        return *this;
    }
    Client(const Client &) = delete;
    Client &operator=(const Client &) = delete;
    ~Client() { walkgen_close(handle_); }

    /// The newest reference since the last take; nullopt when none came.
    Result<std::optional<WalkingReference>> take_reference() const {
        return take<WalkingReference>(walkgen_take_reference);
    }

    /// The next reference, waiting up to `timeout`; nullopt on timeout.
    Result<std::optional<WalkingReference>> wait_reference(std::chrono::nanoseconds timeout) const {
        WalkingReference r{};
        int32_t code = walkgen_wait_reference(handle_, static_cast<uint64_t>(timeout.count()), &r);
        return optional_of(code, r);
    }

    /// The newest daemon status since the last take; nullopt when none came.
    Result<std::optional<DaemonStatus>> take_status() const {
        return take<DaemonStatus>(walkgen_take_status);
    }

    /// The newest robot description since the last take; nullopt when none came.
    Result<std::optional<RobotDescription>> take_robot() const {
        return take<RobotDescription>(walkgen_take_robot);
    }

    /// Publishes a CoM state and notifies the daemon.
    Status publish(const ComState &state) const {
        return status_of(walkgen_publish_com_state(handle_, &state));
    }

    /// Publishes a velocity command and notifies the daemon.
    Status publish(const VelocityCommand &command) const {
        return status_of(walkgen_publish_velocity_command(handle_, &command));
    }

    /// Publishes a footstep plan and notifies the daemon.
    Status publish(const FootstepPlan &plan) const {
        return status_of(walkgen_publish_footstep_plan(handle_, &plan));
    }

    /// Publishes a goal pose and notifies the daemon.
    Status publish(const GoalPose &goal) const {
        return status_of(walkgen_publish_goal(handle_, &goal));
    }

    /// The C handle, for calls the wrapper does not cover.
    WalkgenClient *native() const noexcept { return handle_; }

private:
    explicit Client(WalkgenClient *handle) noexcept : handle_(handle) {}

    template <class T>
    static Result<std::optional<T>> optional_of(int32_t code, const T &value) {
        if (code == WALKGEN_OK) return std::optional<T>(value);
        if (code == WALKGEN_NO_DATA || code == WALKGEN_TIMEOUT) return std::optional<T>();
        return Error::of(code);
    }

    template <class T, class F>
    Result<std::optional<T>> take(F call) const {
        T value{};
        return optional_of(call(handle_, &value), value);
    }

    static Status status_of(int32_t code) {
        if (code == WALKGEN_OK) return std::monostate{};
        return Error::of(code);
    }

    WalkgenClient *handle_;
};

}  // namespace walkgen

#endif  // WALKGEN_HPP
