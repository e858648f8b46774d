//! A process's node in the fleet: it opens the fleet's services with their
//! QoS (a pub-sub half and an event half each) and makes the ports.

use super::error::{PortCreateError, ServiceOpenError};
use super::ports::{Pub, Sub, WireHeader};
use super::spec::{ServiceSpec, COMMAND, PEERS, REPORT, SETPOINT, STATUS, TRUTH};
use iceoryx2::prelude::*;
use std::fmt::Debug;

/// A process's node in the fleet.
#[derive(Debug)]
pub struct FleetNode {
    pub(super) node: Node<ipc::Service>,
    pub(super) name: String,
    /// Some publishers are on other hosts (see [`Sub::wait`]).
    pub(super) linked: bool,
}

impl FleetNode {
    pub fn name(&self) -> &str {
        &self.name
    }

    fn service_name(spec: &ServiceSpec) -> Result<ServiceName, ServiceOpenError> {
        ServiceName::new(spec.name).map_err(|e| ServiceOpenError::Name {
            service: spec.name,
            cause: format!("{e:?}"),
        })
    }

    fn pubsub<T: Debug + ZeroCopySend + 'static>(
        &self,
        spec: &ServiceSpec,
    ) -> Result<
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<
            ipc::Service,
            T,
            WireHeader,
        >,
        ServiceOpenError,
    > {
        self.node
            .service_builder(&Self::service_name(spec)?)
            .publish_subscribe::<T>()
            .user_header::<WireHeader>()
            .max_publishers(spec.max_publishers)
            .max_subscribers(spec.max_subscribers)
            .subscriber_max_buffer_size(spec.buffer)
            .history_size(0)
            .max_nodes(PEERS + 8)
            .open_or_create()
            .map_err(|cause| ServiceOpenError::PubSub {
                service: spec.name,
                cause,
            })
    }

    fn event(
        &self,
        spec: &ServiceSpec,
    ) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>, ServiceOpenError>
    {
        self.node
            .service_builder(&Self::service_name(spec)?)
            .event()
            // The fleet notifies with the default event id only. Every
            // drain of a listener swaps each id's counter (256 by
            // default): about a microsecond a wake-up, a dozen a tick.
            .event_id_max_value(0)
            .max_notifiers(spec.max_publishers)
            .max_listeners(spec.max_subscribers)
            .max_nodes(PEERS + 8)
            .open_or_create()
            .map_err(|cause| ServiceOpenError::Event {
                service: spec.name,
                cause,
            })
    }

    /// Opens (or creates) both halves of a service without keeping ports:
    /// the launcher does this first so every service exists with its QoS.
    pub fn ensure_service<T: Debug + ZeroCopySend + 'static>(
        &self,
        spec: &ServiceSpec,
    ) -> Result<(), ServiceOpenError> {
        self.hold_service::<T>(spec).map(drop)
    }

    /// Creates both halves of a service with its QoS and keeps them open
    /// until the returned handle is dropped: on a host of a fleet that
    /// spans hosts, so the link tunnel finds the fleet's QoS instead of
    /// creating the service with its defaults.
    pub fn hold_service<T: Debug + ZeroCopySend + 'static>(
        &self,
        spec: &ServiceSpec,
    ) -> Result<HeldService, ServiceOpenError> {
        Ok(HeldService {
            _parts: vec![
                Box::new(self.pubsub::<T>(spec)?),
                Box::new(self.event(spec)?),
            ],
        })
    }

    /// [`Self::hold_service`] for the services named in `names`, of those a
    /// link carries (the fault services stay on the world's host: they
    /// serve lockstep only).
    pub fn hold_linked_services(
        &self,
        names: &[&str],
    ) -> Result<Vec<HeldService>, ServiceOpenError> {
        use crate::msg::{Command, Report, SetpointFrame, StatusMsg, TruthFrame};
        let mut v = Vec::new();
        for n in names {
            v.push(match *n {
                "truth" => self.hold_service::<TruthFrame>(&TRUTH)?,
                "report" => self.hold_service::<Report>(&REPORT)?,
                "setpoint" => self.hold_service::<SetpointFrame>(&SETPOINT)?,
                "command" => self.hold_service::<Command>(&COMMAND)?,
                "status" => self.hold_service::<StatusMsg>(&STATUS)?,
                other => return Err(ServiceOpenError::NotLinked(other.to_string())),
            });
        }
        Ok(v)
    }

    pub fn publisher<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        spec: &ServiceSpec,
    ) -> Result<Pub<T>, PortCreateError> {
        let ps = self.pubsub::<T>(spec)?;
        let publisher = ps
            .publisher_builder()
            .max_loaned_samples(2)
            .create()
            .map_err(|cause| PortCreateError::Publisher {
                service: spec.name,
                cause,
            })?;
        let notifier = self
            .event(spec)?
            .notifier_builder()
            .create()
            .map_err(|cause| PortCreateError::Notifier {
                service: spec.name,
                cause,
            })?;
        Ok(Pub {
            publisher,
            notifier,
            name: spec.name,
            sent: 0,
        })
    }

    /// A subscriber that can sleep until its publishers notify.
    pub fn subscriber<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        spec: &ServiceSpec,
    ) -> Result<Sub<T>, PortCreateError> {
        let mut sub = self.quiet_subscriber(spec)?;
        sub.listener = Some(
            self.event(spec)?
                .listener_builder()
                .create()
                .map_err(|cause| PortCreateError::Listener {
                    service: spec.name,
                    cause,
                })?,
        );
        Ok(sub)
    }

    /// A subscriber without a listener: for a reader that only drains at
    /// times of its own choosing. Publishers then do not wake it (each
    /// listener costs the publisher a syscall per notification).
    pub fn quiet_subscriber<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        spec: &ServiceSpec,
    ) -> Result<Sub<T>, PortCreateError> {
        let ps = self.pubsub::<T>(spec)?;
        let subscriber = ps
            .subscriber_builder()
            .buffer_size(spec.buffer)
            .create()
            .map_err(|cause| PortCreateError::Subscriber {
                service: spec.name,
                cause,
            })?;
        Ok(Sub {
            subscriber,
            listener: None,
            name: spec.name,
            received: 0,
            foreign: 0,
            linked: self.linked,
        })
    }
}

/// Services kept open by [`FleetNode::hold_service`].
#[derive(Debug)]
pub struct HeldService {
    _parts: Vec<Box<dyn std::any::Any>>,
}
