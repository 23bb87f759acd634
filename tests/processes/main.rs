//! The tests of real processes, one binary: the `walkgen` binary (`CARGO_BIN_EXE_walkgen`, of
//! the profile under test) started as a user or a robot integrator would, its command line
//! and configuration file, the iceoryx2 edge, the live processes end to end, the
//! fault-injection suite, the recording and its replay, the Python client, the C++ tracker on walkgen-client (built with CMake
//! and g++) and the QP export (checked with DAQP from Python). Each test gets its own iceoryx2 domain and
//! scratch folder (named by this process's id and the test), so they run side by side.
//!
//! Run: `cargo test --profile test-opt --test processes`; the Python client and the DAQP check,
//! ignored unless asked for: `cargo test --profile test-opt --test processes -- --ignored
//! python_client` (and `qp_export_python`, `visual_servo`, `record_python`,
//! `view_in_a_headless_browser`, `ipc_root_foreign_owner_is_refused`).

mod live;

mod cli;
mod config_file;
mod cpp_tracker;
mod e2e;
mod faults;
mod ipc_root;
mod ipc_topics;
mod nmpc_daemon;
mod plans;
mod python_client;
mod qp_export;
mod record;
mod view;
mod visual_servo;
