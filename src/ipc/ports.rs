//! Typed sender and receiver over a topic: a publish-subscribe port plus the event port of the
//! same service name. Opening them may allocate and retry; sending and receiving do not.
//!
//! A receiver that waits for its writers holds a listener; one that only polls (the daemon's
//! commands, and its states when its clock starts the ticks) holds none, so that the writers'
//! notifications cost nobody a system call: a notifier sends one datagram per listener.

use std::fmt::Debug;
use std::time::Duration;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event, publish_subscribe};

use super::{IpcError, MAX_NODES, Topic};

/// Attempts to open a service that another process is creating at the same moment.
const OPEN_ATTEMPTS: u32 = 50;
const OPEN_RETRY: Duration = Duration::from_millis(10);

/// Publishes on one topic and wakes its readers.
pub struct Sender<T: Debug + ZeroCopySend + Copy + 'static> {
    topic: &'static str,
    publisher: Publisher<ipc::Service, T, ()>,
    notifier: Notifier<ipc::Service>,
    _services: (
        publish_subscribe::PortFactory<ipc::Service, T, ()>,
        event::PortFactory<ipc::Service>,
    ),
}

/// Receives from one topic.
pub struct Receiver<T: Debug + ZeroCopySend + Copy + 'static> {
    topic: &'static str,
    subscriber: Subscriber<ipc::Service, T, ()>,
    /// `None` for a polled receiver ([`Waking::Polled`]).
    listener: Option<Listener<ipc::Service>>,
    _services: (
        publish_subscribe::PortFactory<ipc::Service, T, ()>,
        event::PortFactory<ipc::Service>,
    ),
}

fn retry<R, E: Debug>(mut attempt: impl FnMut() -> Result<R, E>) -> Result<R, String> {
    let mut last = String::new();
    for _ in 0..OPEN_ATTEMPTS {
        match attempt() {
            Ok(r) => return Ok(r),
            Err(e) => last = format!("{e:?}"),
        }
        std::thread::sleep(OPEN_RETRY);
    }
    Err(last)
}

type Services<T> = (
    publish_subscribe::PortFactory<ipc::Service, T, ()>,
    event::PortFactory<ipc::Service>,
);

fn open_services<T>(
    node: &Node<ipc::Service>,
    service: &str,
    topic: Topic,
) -> Result<Services<T>, IpcError>
where
    T: Debug + ZeroCopySend + Copy + 'static,
{
    let name: ServiceName = service.try_into().map_err(|e| IpcError::Service {
        service: service.into(),
        reason: format!("invalid service name: {e:?}"),
    })?;
    let cap = topic.capacity();
    let data = retry(|| {
        node.service_builder(&name)
            .publish_subscribe::<T>()
            .history_size(cap.history)
            .subscriber_max_buffer_size(cap.buffer)
            .max_publishers(cap.publishers)
            .max_subscribers(cap.subscribers)
            .max_nodes(MAX_NODES)
            .enable_safe_overflow(true)
            .open_or_create()
    })
    .map_err(|reason| IpcError::Service {
        service: service.into(),
        reason,
    })?;
    let wake = retry(|| {
        node.service_builder(&name)
            .event()
            .max_nodes(MAX_NODES)
            .open_or_create()
    })
    .map_err(|reason| IpcError::Service {
        service: format!("{service} (event)"),
        reason,
    })?;
    Ok((data, wake))
}

fn port_error(port: &'static str, service: &str, e: impl Debug) -> IpcError {
    IpcError::Port {
        port,
        service: service.into(),
        reason: format!("{e:?}"),
    }
}

pub(super) fn open_sender<T>(
    node: &Node<ipc::Service>,
    service: &str,
    topic: Topic,
) -> Result<Sender<T>, IpcError>
where
    T: Debug + ZeroCopySend + Copy + 'static,
{
    let (data, wake) = open_services::<T>(node, service, topic)?;
    let publisher = retry(|| data.publisher_builder().create())
        .map_err(|e| port_error("publisher", service, e))?;
    let notifier = retry(|| wake.notifier_builder().create())
        .map_err(|e| port_error("notifier", service, e))?;
    Ok(Sender {
        topic: topic.name(),
        publisher,
        notifier,
        _services: (data, wake),
    })
}

/// Whether a [`Receiver`] can sleep until its writers notify.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Waking {
    /// With a listener: [`Receiver::wait`] and [`Receiver::wait_until_ns`] sleep until a
    /// notification; every drain also reads the pending notifications.
    Notified,
    /// Without a listener: the writers' notifications do not reach it, and its waits sleep
    /// [`POLL_PERIOD`] at most before the caller drains again.
    Polled,
}

/// How long a polled receiver's wait sleeps at most.
pub const POLL_PERIOD: Duration = Duration::from_millis(1);

pub(super) fn open_receiver<T>(
    node: &Node<ipc::Service>,
    service: &str,
    topic: Topic,
    wake_mode: Waking,
) -> Result<Receiver<T>, IpcError>
where
    T: Debug + ZeroCopySend + Copy + 'static,
{
    let (data, wake) = open_services::<T>(node, service, topic)?;
    let subscriber = retry(|| data.subscriber_builder().create())
        .map_err(|e| port_error("subscriber", service, e))?;
    let listener = match wake_mode {
        Waking::Notified => Some(
            retry(|| wake.listener_builder().create())
                .map_err(|e| port_error("listener", service, e))?,
        ),
        Waking::Polled => None,
    };
    Ok(Receiver {
        topic: topic.name(),
        subscriber,
        listener,
        _services: (data, wake),
    })
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Sender<T> {
    /// Publishes `value` (zero-copy: written straight into shared memory) and notifies the
    /// readers. Returns the number of subscribers it reached.
    pub fn send(&self, value: &T) -> Result<usize, IpcError> {
        let reached = self.publish(value)?;
        self.notify()?;
        Ok(reached)
    }

    /// The first half of [`Self::send`]: publishes `value` without notifying the readers
    /// (a reader that polls sees it; one that waits does not wake until [`Self::notify`]).
    /// Returns the number of subscribers it reached.
    pub fn publish(&self, value: &T) -> Result<usize, IpcError> {
        let topic = self.topic;
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|reason| IpcError::Loan { topic, reason })?;
        sample
            .write_payload(*value)
            .send()
            .map_err(|reason| IpcError::Send { topic, reason })
    }

    /// The second half of [`Self::send`]: wakes the readers that wait (one datagram per
    /// listener). Returns how many were notified.
    pub fn notify(&self) -> Result<usize, IpcError> {
        let topic = self.topic;
        self.notifier
            .notify()
            .map_err(|reason| IpcError::Notify { topic, reason })
    }
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Receiver<T> {
    /// Calls `each` on every queued sample, oldest first, and returns how many there were.
    /// Also clears pending wake-ups. Non-blocking.
    pub fn drain(&self, mut each: impl FnMut(&T)) -> Result<usize, IpcError> {
        self.drain_from(|_, v| each(v))
    }

    /// As [`Self::drain`], also passing the id of the iceoryx2 publisher of each sample (unique
    /// per publisher port: a restarted process has a new one).
    pub fn drain_from(&self, mut each: impl FnMut(u128, &T)) -> Result<usize, IpcError> {
        let topic = self.topic;
        self.forget_notifications();
        let mut count = 0;
        while let Some(sample) = self
            .subscriber
            .receive()
            .map_err(|reason| IpcError::Receive { topic, reason })?
        {
            each(sample.header().publisher_id().value(), &*sample);
            count += 1;
        }
        Ok(count)
    }

    /// The newest queued sample, discarding older ones. Non-blocking.
    pub fn latest(&self) -> Result<Option<T>, IpcError> {
        let mut newest = None;
        self.drain(|v| newest = Some(*v))?;
        Ok(newest)
    }

    /// Sleeps until a writer notifies or `timeout` passes (for event-driven processes, never
    /// in the daemon's tick). Returns true when woken by a notification. A polled receiver
    /// sleeps `timeout` or [`POLL_PERIOD`], the shorter, and returns false.
    pub fn wait(&self, timeout: Duration) -> bool {
        match &self.listener {
            Some(listener) => matches!(listener.timed_wait(|_| {}, timeout), Ok(n) if n > 0),
            None => {
                std::thread::sleep(timeout.min(POLL_PERIOD));
                false
            }
        }
    }

    /// Sleeps until a writer notifies or the absolute CLOCK_MONOTONIC time `deadline_ns`
    /// passes; a wake-up without a notification (a signal) waits again for the time left.
    /// Returns true when woken by a notification. Allocation-free: the daemon's state-driven
    /// loop waits here between its ticks. A polled receiver sleeps until the deadline or for
    /// [`POLL_PERIOD`], the sooner, and returns false.
    ///
    /// It polls the listener's socket with `ppoll` (an hrtimer, as precise as the thread's
    /// timer slack) rather than calling iceoryx2's `timed_wait`: that sets `SO_RCVTIMEO`, which
    /// the kernel rounds up to whole jiffies (4 ms at `HZ=250`).
    pub fn wait_until_ns(&self, deadline_ns: u64) -> bool {
        let Some(listener) = &self.listener else {
            let left_ns = deadline_ns.saturating_sub(crate::rt::monotonic_now_ns());
            std::thread::sleep(Duration::from_nanos(left_ns).min(POLL_PERIOD));
            return false;
        };
        // SAFETY: the descriptor belongs to the listener, which outlives this call; it is only
        // polled, never closed or read here.
        let fd = unsafe { listener.file_descriptor().native_handle() };
        loop {
            let left_ns = deadline_ns.saturating_sub(crate::rt::monotonic_now_ns());
            if left_ns == 0 {
                return false;
            }
            let timeout = libc::timespec {
                tv_sec: (left_ns / 1_000_000_000) as libc::time_t,
                tv_nsec: (left_ns % 1_000_000_000) as libc::c_long,
            };
            let mut poll = libc::pollfd {
                fd,
                events: libc::POLLIN,
                revents: 0,
            };
            // SAFETY: one valid pollfd, a valid timespec, no signal mask.
            let ready = unsafe { libc::ppoll(&mut poll, 1, &timeout, std::ptr::null()) };
            // Readable: collect the notifications (which empties the socket). A timeout or
            // EINTR: the loop checks the time left.
            if ready > 0 && matches!(listener.try_wait(|_| {}), Ok(n) if n > 0) {
                return true;
            }
        }
    }

    /// Forgets the notifications received so far, leaving the samples queued. Non-blocking;
    /// nothing to do for a polled receiver.
    pub fn forget_notifications(&self) {
        if let Some(listener) = &self.listener {
            let _ = listener.try_wait(|_| {});
        }
    }
}
