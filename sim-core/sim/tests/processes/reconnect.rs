//! Processes come and go: a killed client is replaced by another that connects, and a solver
//! killed with SIGKILL comes up again on the same services and hears the client that kept
//! running.

use crate::SIM;
use sim_ipc::{CommandSource, SafetyState};
use sim_testkit::process::*;

#[test]
fn a_killed_client_is_replaced_by_another_that_connects() {
    let prefix = prefix("client");
    let (_, slew) = driven_coordinate(0);
    let client = Client::new(&prefix);
    let mut solver = Proc::solver(SIM, &prefix, &["--watchdog-ms", "200"]);
    client.wait_state("from the solver", || solver.assert_running(), |_| true);

    let mut first = Proc::script(SIM, &prefix, &["--set", "0=0.5"]);
    let a = client.wait_state(
        "turning left on the first client's commands",
        || {
            solver.assert_running();
            first.assert_running();
        },
        |s| {
            s.command_source == CommandSource::Scripted as u32
                && s.safety_state == SafetyState::Ok as u32
                && s.v[slew] > 0.2
        },
    );
    first.kill();

    let mut second = Proc::script(SIM, &prefix, &["--set", "0=-0.5"]);
    let b = client.wait_state(
        "turning right on the second client's commands",
        || {
            solver.assert_running();
            second.assert_running();
        },
        |s| s.safety_state == SafetyState::Ok as u32 && s.v[slew] < -0.2,
    );
    assert!(b.commands_received > a.commands_received);
    assert_eq!(b.command_source, CommandSource::Scripted as u32);
    second.terminate();
    assert!(solver.terminate().success(), "{}", solver.stderr());
}

#[test]
fn a_solver_killed_with_sigkill_restarts_and_the_client_reconnects() {
    let prefix = prefix("restart");
    let client = Client::new(&prefix);
    let mut script = Proc::script(SIM, &prefix, &["--set", "0=0.3"]);
    let mut solver = Proc::solver(SIM, &prefix, &[]);
    let before = client.wait_state(
        "driven by the script",
        || {
            solver.assert_running();
            script.assert_running();
        },
        |s| s.command_source == CommandSource::Scripted as u32 && s.step_count > 200,
    );

    // SIGKILL: its node, ports and shared memory stay behind.
    solver.kill();
    let mut successor = Proc::solver(SIM, &prefix, &[]);
    let after = client.wait_state(
        "from the restarted solver, driven by the same script",
        || {
            successor.assert_running();
            script.assert_running();
        },
        |s| {
            s.seq < before.seq
                && s.step_count < before.step_count
                && s.command_source == CommandSource::Scripted as u32
                && s.last_command_seq > before.last_command_seq
                && s.safety_state == SafetyState::Ok as u32
        },
    );
    assert!(after.commands_received > 0);
    // The control service of the successor answers too.
    let r = client.control(&sim_ipc::ControlRequest::of(sim_ipc::ControlKind::Ping));
    assert_eq!(r.status, sim_ipc::ControlStatus::Ok as u32);
    script.terminate();
    assert!(successor.terminate().success(), "{}", successor.stderr());
}
