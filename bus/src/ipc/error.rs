//! One error type per IPC operation, each naming what failed and, where
//! iceoryx2 failed, its cause (as iceoryx2 itself has one error enum per
//! operation).

use iceoryx2::node::NodeCreationFailure;
use iceoryx2::port::listener::{ListenerCreateError, ListenerWaitError};
use iceoryx2::port::notifier::{NotifierCreateError, NotifierNotifyError};
use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2::port::subscriber::SubscriberCreateError;
use iceoryx2::port::LoanError;
use iceoryx2::service::builder::event::EventOpenOrCreateError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError;

/// A fleet or host name that cannot name a fleet's domain
/// ([`super::Fleet::new`], [`super::Fleet::on_host`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FleetNameError {
    /// The fleet name breaks the naming rule.
    #[error("invalid fleet name `{0}`: use 1 to 32 letters, digits, `_` or `-`")]
    Fleet(String),
    /// The host name breaks the naming rule.
    #[error("invalid host name `{0}`: use 1 to 8 of a-z and 0-9")]
    Host(String),
    /// iceoryx2 refused the resulting file-name prefix.
    #[error("fleet prefix {prefix}: {cause} (use a shorter fleet name)")]
    Prefix {
        /// The prefix that was refused.
        prefix: String,
        /// iceoryx2's reason.
        cause: String,
    },
}

/// The domain's iceoryx2 configuration could not be written as TOML
/// ([`super::Fleet::config_toml`]).
#[derive(Debug, thiserror::Error)]
#[error("iceoryx2 config as TOML: {0}")]
pub struct ConfigTomlError(#[from] pub toml::ser::Error);

/// A node could not be created ([`super::Fleet::node`]).
#[derive(Debug, thiserror::Error)]
pub enum NodeCreateError {
    /// iceoryx2 refused the node name.
    #[error("node name {name}: {cause} (use a shorter name of letters, digits and `-`)")]
    Name {
        /// The refused name.
        name: String,
        /// iceoryx2's reason.
        cause: String,
    },
    /// iceoryx2 could not create the node.
    #[error(
        "cannot create node `{node}` in fleet `{fleet}`: {cause:?} (check /dev/shm's free \
         space and permissions)"
    )]
    Create {
        /// The node's name.
        node: String,
        /// The fleet's name.
        fleet: String,
        /// iceoryx2's reason.
        #[source]
        cause: NodeCreationFailure,
    },
}

/// A service could not be opened or created ([`super::FleetNode::ensure_service`]
/// and the port constructors).
#[derive(Debug, thiserror::Error)]
pub enum ServiceOpenError {
    /// iceoryx2 refused the service name.
    #[error("service name {service}: {cause}")]
    Name {
        /// The service.
        service: &'static str,
        /// iceoryx2's reason.
        cause: String,
    },
    /// The publish-subscribe half could not be opened or created.
    #[error(
        "cannot open service `{service}`: {cause:?} (every process of a fleet must be the same \
         build; a fleet of this name from another build may still be running: pick another --fleet)"
    )]
    PubSub {
        /// The service.
        service: &'static str,
        /// iceoryx2's reason.
        #[source]
        cause: PublishSubscribeOpenOrCreateError,
    },
    /// The event half could not be opened or created.
    #[error(
        "cannot open event service `{service}`: {cause:?} (every process of a fleet must be the \
         same build; a fleet of this name from another build may still be running: pick another --fleet)"
    )]
    Event {
        /// The service.
        service: &'static str,
        /// iceoryx2's reason.
        #[source]
        cause: EventOpenOrCreateError,
    },
    /// [`super::FleetNode::hold_linked_services`] was given a service a
    /// link does not carry.
    #[error("`{0}` is not a linked service (use truth, report, setpoint, command or status)")]
    NotLinked(String),
}

/// A port (publisher, subscriber, notifier, listener) could not be
/// created ([`super::FleetNode::publisher`], [`super::FleetNode::subscriber`],
/// [`super::FleetNode::quiet_subscriber`]).
#[derive(Debug, thiserror::Error)]
pub enum PortCreateError {
    /// Its service could not be opened.
    #[error(transparent)]
    Service(#[from] ServiceOpenError),
    /// The publisher could not be created.
    #[error(
        "cannot publish on `{service}`: {cause:?} (the service has room for its fleet's \
         publishers only: is a second fleet of this name running?)"
    )]
    Publisher {
        /// The service.
        service: &'static str,
        /// iceoryx2's reason.
        #[source]
        cause: PublisherCreateError,
    },
    /// The notifier could not be created.
    #[error("cannot notify on `{service}`: {cause:?} (too many notifiers on the service?)")]
    Notifier {
        /// The service.
        service: &'static str,
        /// iceoryx2's reason.
        #[source]
        cause: NotifierCreateError,
    },
    /// The subscriber could not be created.
    #[error(
        "cannot subscribe to `{service}`: {cause:?} (the service has room for its fleet's \
         subscribers only: is a second fleet of this name running?)"
    )]
    Subscriber {
        /// The service.
        service: &'static str,
        /// iceoryx2's reason.
        #[source]
        cause: SubscriberCreateError,
    },
    /// The listener could not be created.
    #[error("cannot listen on `{service}`: {cause:?} (too many listeners on the service?)")]
    Listener {
        /// The service.
        service: &'static str,
        /// iceoryx2's reason.
        #[source]
        cause: ListenerCreateError,
    },
}

/// A sample could not be sent ([`super::Pub::send`]).
#[derive(Debug, thiserror::Error)]
pub enum SendError {
    /// No sample could be loaned.
    #[error("loan on `{service}`: {cause:?} (out of shared memory for samples?)")]
    Loan {
        /// The service.
        service: &'static str,
        /// iceoryx2's reason.
        #[source]
        cause: LoanError,
    },
    /// The sample could not be delivered.
    #[error("send on `{service}`: {cause:?}")]
    Send {
        /// The service.
        service: &'static str,
        /// iceoryx2's reason.
        #[source]
        cause: iceoryx2::port::SendError,
    },
    /// The readers could not be woken.
    #[error("notify on `{service}`: {cause:?}")]
    Notify {
        /// The service.
        service: &'static str,
        /// iceoryx2's reason.
        #[source]
        cause: NotifierNotifyError,
    },
}

/// Waiting on a listener failed ([`super::Sub::wait`]).
#[derive(Debug, thiserror::Error)]
#[error("wait on `{service}`: {cause}")]
pub struct WaitError {
    /// The service.
    pub service: &'static str,
    /// What failed.
    #[source]
    pub cause: WaitCause,
}

/// Why a wait failed: the poll of the listener's socket, or iceoryx2's
/// collection of the notifications.
#[derive(Debug, thiserror::Error)]
pub enum WaitCause {
    /// `ppoll(2)` on the listener's file descriptor.
    #[error("poll: {0}")]
    Poll(std::io::Error),
    /// iceoryx2's `try_wait`.
    #[error("{0:?}")]
    Listener(ListenerWaitError),
}

/// Receiving failed ([`super::Sub::drain`]).
#[derive(Debug, thiserror::Error)]
#[error("receive on `{service}`: {cause:?}")]
pub struct ReceiveError {
    /// The service.
    pub service: &'static str,
    /// iceoryx2's reason.
    #[source]
    pub cause: iceoryx2::port::ReceiveError,
}

/// Any failure of the bus's operations, for a process's own error type to
/// hold in one variant ([`crate::from_ipc_errors`] converts each
/// per-operation error into it).
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    /// `--fleet` / `--host` name no fleet domain.
    #[error(transparent)]
    Fleet(#[from] FleetNameError),
    /// The process's node cannot be created.
    #[error(transparent)]
    Node(#[from] NodeCreateError),
    /// A port cannot be created.
    #[error(transparent)]
    Port(#[from] PortCreateError),
    /// A message cannot be sent.
    #[error(transparent)]
    Send(#[from] SendError),
    /// Waiting on a service failed.
    #[error(transparent)]
    Wait(#[from] WaitError),
    /// Receiving on a service failed.
    #[error(transparent)]
    Receive(#[from] ReceiveError),
}

/// `impl From<E> for $t` for every per-operation bus error `E`, through
/// `$t::Ipc(IpcError)`, so that `?` works on each.
#[macro_export]
macro_rules! from_ipc_errors {
    ($t:ty) => {
        $crate::from_ipc_errors!($t: FleetNameError, NodeCreateError, PortCreateError, SendError, WaitError, ReceiveError);
    };
    ($t:ty: $($e:ident),*) => {
        $(impl From<$crate::ipc::$e> for $t {
            fn from(e: $crate::ipc::$e) -> Self {
                Self::Ipc($crate::ipc::IpcError::from(e))
            }
        })*
    };
}
