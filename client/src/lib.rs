//! walkgen-client: walkgen's iceoryx2 services behind a C ABI, for whole-body trackers and
//! command publishers written in C or C++, without iceoryx2's C++ bindings. It is built on
//! [`walkgen::ipc`] (the same services, capacities and type names as the daemon's) and
//! [`walkgen::msg`] (the same structs), as a `cdylib`, a `staticlib` and an `rlib`.
//!
//! - [`abi`]: the `walkgen_*` functions: open a client on a domain and root path, take the
//!   newest reference or wait for the next one, take the status and the robot description,
//!   publish a CoM state, a velocity command, a footstep plan or a goal. Integer result codes
//!   ([`error::Code`]), no panic across the boundary, no allocation of its own after opening
//!   (iceoryx2 0.10 allocates one `Rc` per published sample).
//!
//! A new topic is a line or two in each place: a [`client::Ports`] bit, a port and a method
//! of [`client::Client`], a `walkgen_*` function in [`abi`] over its generic helper, its
//! prototype and port in [`header`], and a method of `walkgen.hpp`; a new or grown message
//! is one entry of the struct table in [`header`].
//! - [`header`]: `include/walkgen.h`, generated from the Rust types and checked against them
//!   by compiling it (`tests/header.rs`).
//! - [`client`]: the Rust client behind the handle.
//!
//! `include/walkgen.hpp` is a header-only C++17 wrapper; `CMakeLists.txt` exports the CMake
//! target `walkgen-client::walkgen-client`; `examples/cpp_tracker/` uses both.

#![warn(missing_docs)]

pub mod abi;
pub mod client;
pub mod error;
pub mod header;
