//! The command publisher every input bridge shares: one iceoryx2 publisher on
//! `{prefix}/command`, sequence numbers, send stamps, the source, and the neutral command.

use sim_ipc::iceoryx2::node::Node;
use sim_ipc::iceoryx2::port::publisher::Publisher;
use sim_ipc::{
    self as ipc, COMMAND_FLAG_NEUTRAL, CommandMsg, CommandSource, Ipc, IpcError, MAX_CHANNELS,
    Message,
};

/// One sample as a bridge produces it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandSample {
    pub channels: [f64; MAX_CHANNELS],
    pub throttle: f64,
    pub buttons: u32,
    /// Operator requests neutral (dead-man released, stop button, device gone).
    pub neutral: bool,
}

impl Default for CommandSample {
    fn default() -> Self {
        CommandSample::neutral(0.0)
    }
}

impl CommandSample {
    /// Every channel 0 and the neutral flag set, with `throttle`.
    pub fn neutral(throttle: f64) -> CommandSample {
        CommandSample {
            channels: [0.0; MAX_CHANNELS],
            throttle,
            buttons: 0,
            neutral: true,
        }
    }

    /// The message this sample becomes (without seq and stamp).
    pub fn to_msg(&self, source: CommandSource) -> CommandMsg {
        let mut m = CommandMsg::new();
        m.source = source as u32;
        m.channels = self.channels;
        m.throttle = self.throttle;
        m.buttons = self.buttons;
        m.flags = if self.neutral {
            COMMAND_FLAG_NEUTRAL
        } else {
            0
        };
        m
    }
}

/// Publishes [`CommandSample`]s with consecutive `seq` and a `CLOCK_MONOTONIC` send stamp.
pub struct CommandPublisher {
    // Field order: the publisher must drop before its node.
    publisher: Publisher<Ipc, CommandMsg, ()>,
    _node: Node<Ipc>,
    source: CommandSource,
    seq: u64,
    /// Publishes that failed (loan or send).
    pub failures: u64,
    last: Option<CommandSample>,
}

impl CommandPublisher {
    /// A node named `node_name` and a publisher on `{prefix}/command`. The service is
    /// opened (or created) here, so the bridge may start before the solver.
    pub fn new(
        prefix: &str,
        node_name: &str,
        source: CommandSource,
    ) -> Result<CommandPublisher, IpcError> {
        let node = ipc::node(node_name)?;
        let service = ipc::open_command(&node, prefix)?;
        let publisher = ipc::publisher(&service)?;
        Ok(CommandPublisher {
            publisher,
            _node: node,
            source,
            seq: 0,
            failures: 0,
            last: None,
        })
    }

    /// Publishes `sample`; returns its seq.
    pub fn publish(&mut self, sample: &CommandSample) -> Result<u64, IpcError> {
        let mut m = sample.to_msg(self.source);
        self.seq += 1;
        m.seq = self.seq;
        m.send_time_ns = ipc::monotonic_ns();
        match ipc::publish(&self.publisher, &m) {
            Ok(_) => {
                self.last = Some(*sample);
                Ok(self.seq)
            }
            Err(e) => {
                self.failures += 1;
                Err(e)
            }
        }
    }

    /// Commands published so far (the last seq).
    pub fn published(&self) -> u64 {
        self.seq
    }

    /// The last sample published.
    pub fn last(&self) -> Option<&CommandSample> {
        self.last.as_ref()
    }
}
