//! What can go wrong at the iceoryx2 edge.

/// An iceoryx2 failure, naming the service or setting involved.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum IpcError {
    /// An IPC setting cannot be turned into an iceoryx2 configuration.
    #[error("invalid IPC setting: {what}")]
    Config {
        /// The setting and why it is invalid.
        what: String,
    },
    /// The root path or a file of the domain is not private to this user ([`super::root`]).
    #[error("{}: {problem}. Fix: {fix}", path.display())]
    Unsafe {
        /// The path.
        path: std::path::PathBuf,
        /// What is wrong with it.
        problem: String,
        /// What to do.
        fix: String,
    },
    /// The iceoryx2 node could not be created (shared memory or root path not writable).
    #[error("cannot join the iceoryx2 domain: {reason}")]
    Node {
        /// iceoryx2's error.
        reason: String,
    },
    /// A service could not be opened or created (usually: another process created it with
    /// other capacities or another message layout, or its limits are exhausted).
    #[error("cannot open service {service:?}: {reason}")]
    Service {
        /// Full service name.
        service: String,
        /// iceoryx2's error.
        reason: String,
    },
    /// A port (publisher, subscriber, notifier, listener) could not be created.
    #[error("cannot create a {port} on {service:?}: {reason}")]
    Port {
        /// Which kind of port.
        port: &'static str,
        /// Full service name.
        service: String,
        /// iceoryx2's error.
        reason: String,
    },
    /// Sending a sample failed (hot path: no allocation, the topic and iceoryx2's error).
    #[error("sending on {topic} failed: {reason:?}")]
    Send {
        /// Topic name.
        topic: &'static str,
        /// iceoryx2's error.
        reason: iceoryx2::port::SendError,
    },
    /// Loaning a sample failed.
    #[error("loaning a sample on {topic} failed: {reason:?}")]
    Loan {
        /// Topic name.
        topic: &'static str,
        /// iceoryx2's error.
        reason: iceoryx2::port::LoanError,
    },
    /// Receiving failed.
    #[error("receiving on {topic} failed: {reason:?}")]
    Receive {
        /// Topic name.
        topic: &'static str,
        /// iceoryx2's error.
        reason: iceoryx2::port::ReceiveError,
    },
    /// The wake-up notification after a sample failed.
    #[error("notifying on {topic} failed: {reason:?}")]
    Notify {
        /// Topic name.
        topic: &'static str,
        /// iceoryx2's error.
        reason: iceoryx2::port::notifier::NotifierNotifyError,
    },
}
