//! What a call of the C API returns: the result codes ([`Code`], the `WALKGEN_*` values of
//! `walkgen.h`, named by `walkgen_error_name`) and the failures behind the negative ones
//! ([`ClientError`]).

use walkgen::ipc::IpcError;

/// The result of a C API call. Zero and the positive values are outcomes, the negative ones
/// failures. The values are part of the ABI: never renumber one, only add.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(i32)]
pub enum Code {
    /// Done.
    Ok = 0,
    /// Nothing new on the topic since the last take (the output is left untouched).
    NoData = 1,
    /// The wait ended without a new sample (the output is left untouched).
    Timeout = 2,
    /// A pointer argument that must not be NULL was NULL.
    NullArgument = -1,
    /// A string argument was not UTF-8, or not a valid iceoryx2 domain, root path or service
    /// prefix.
    InvalidArgument = -2,
    /// The client was opened without the port this call needs (its `WALKGEN_PORT_*` bit).
    PortNotOpen = -3,
    /// The iceoryx2 node could not be created (shared memory or root path not writable).
    Node = -4,
    /// A service could not be opened: another iceoryx2 version (`ServiceInCorruptedState`),
    /// another message layout (`IncompatibleTypes`), other capacities, or its limits reached.
    Service = -5,
    /// A port (publisher, subscriber, notifier, listener) could not be created.
    Port = -6,
    /// Loaning, sending or notifying a sample failed.
    Send = -7,
    /// Receiving a sample failed.
    Receive = -8,
    /// A received message carried another `version` than `WALKGEN_MESSAGE_VERSION` (a daemon of
    /// another release); it was dropped.
    Version = -9,
    /// The library panicked (a bug); the panic was caught at the boundary.
    Panic = -10,
    /// The root path, or a file of the domain in `/dev/shm`, is not private to this user: it
    /// belongs to another user, others may write it, or it is a symbolic link
    /// (`walkgen_last_error_message` names the path and the fix).
    UnsafeRoot = -11,
}

impl Code {
    /// Every code, in the order of `walkgen.h`.
    pub const ALL: [Code; 14] = [
        Code::Ok,
        Code::NoData,
        Code::Timeout,
        Code::NullArgument,
        Code::InvalidArgument,
        Code::PortNotOpen,
        Code::Node,
        Code::Service,
        Code::Port,
        Code::Send,
        Code::Receive,
        Code::Version,
        Code::Panic,
        Code::UnsafeRoot,
    ];

    /// The C name of the code (`WALKGEN_OK`, `WALKGEN_ERR_SERVICE`, ...), NUL-terminated.
    pub fn c_name(self) -> &'static str {
        match self {
            Code::Ok => "WALKGEN_OK\0",
            Code::NoData => "WALKGEN_NO_DATA\0",
            Code::Timeout => "WALKGEN_TIMEOUT\0",
            Code::NullArgument => "WALKGEN_ERR_NULL_ARGUMENT\0",
            Code::InvalidArgument => "WALKGEN_ERR_INVALID_ARGUMENT\0",
            Code::PortNotOpen => "WALKGEN_ERR_PORT_NOT_OPEN\0",
            Code::Node => "WALKGEN_ERR_NODE\0",
            Code::Service => "WALKGEN_ERR_SERVICE\0",
            Code::Port => "WALKGEN_ERR_PORT\0",
            Code::Send => "WALKGEN_ERR_SEND\0",
            Code::Receive => "WALKGEN_ERR_RECEIVE\0",
            Code::Version => "WALKGEN_ERR_VERSION\0",
            Code::Panic => "WALKGEN_ERR_PANIC\0",
            Code::UnsafeRoot => "WALKGEN_ERR_UNSAFE_ROOT\0",
        }
    }

    /// What the code means, one line, for the header.
    pub fn meaning(self) -> &'static str {
        match self {
            Code::Ok => "done",
            Code::NoData => "nothing new since the last take; the output is untouched",
            Code::Timeout => "no new sample within the timeout; the output is untouched",
            Code::NullArgument => "a pointer argument was NULL",
            Code::InvalidArgument => {
                "a string was not UTF-8, or not a valid domain, root path or service prefix"
            }
            Code::PortNotOpen => "the client was opened without this call's WALKGEN_PORT_* bit",
            Code::Node => "the iceoryx2 node could not be created",
            Code::Service => {
                "a service could not be opened (another iceoryx2 version: \
                 ServiceInCorruptedState; another layout: IncompatibleTypes; limits)"
            }
            Code::Port => "a publisher, subscriber, notifier or listener could not be created",
            Code::Send => "loaning, sending or notifying a sample failed",
            Code::Receive => "receiving a sample failed",
            Code::Version => "a received message had another version; it was dropped",
            Code::Panic => "the library panicked (a bug); caught at the boundary",
            Code::UnsafeRoot => {
                "the root path or a file of the domain belongs to another user or is writable \
                 by others; the last error message names it and the fix"
            }
        }
    }
}

/// Why a call failed; [`ClientError::code`] is what the C caller sees, and the message is kept
/// for `walkgen_last_error_message`.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// A pointer argument was NULL.
    #[error("argument {0} is NULL")]
    NullArgument(&'static str),
    /// A string argument is not usable.
    #[error("argument {argument}: {why}")]
    InvalidArgument {
        /// Which argument.
        argument: &'static str,
        /// Why.
        why: String,
    },
    /// The port of this call was not opened.
    #[error("the client was opened without the {0} port")]
    PortNotOpen(&'static str),
    /// iceoryx2 failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// A message of an unknown layout version arrived.
    #[error("a {topic} message has version {found}, this library knows {expected}")]
    Version {
        /// The topic.
        topic: &'static str,
        /// The version it carried.
        found: u32,
        /// `MESSAGE_VERSION` of this library.
        expected: u32,
    },
    /// A panic was caught at the boundary.
    #[error("panic in walkgen-client: {0}")]
    Panic(String),
}

impl ClientError {
    /// The code the C caller sees.
    pub fn code(&self) -> Code {
        match self {
            ClientError::NullArgument(_) => Code::NullArgument,
            ClientError::InvalidArgument { .. } => Code::InvalidArgument,
            ClientError::PortNotOpen(_) => Code::PortNotOpen,
            ClientError::Ipc(e) => match e {
                IpcError::Config { .. } => Code::InvalidArgument,
                IpcError::Unsafe { .. } => Code::UnsafeRoot,
                IpcError::Node { .. } => Code::Node,
                IpcError::Service { .. } => Code::Service,
                IpcError::Port { .. } => Code::Port,
                IpcError::Send { .. } | IpcError::Loan { .. } | IpcError::Notify { .. } => {
                    Code::Send
                }
                IpcError::Receive { .. } => Code::Receive,
            },
            ClientError::Version { .. } => Code::Version,
            ClientError::Panic(_) => Code::Panic,
        }
    }
}
