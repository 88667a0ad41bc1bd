//! The joystick bridge process (`io-bridge joystick`): live evdev devices (by name or
//! path, reconnecting) or recorded `input_event` streams, through a mapping, published as
//! commands at each `SYN_REPORT`, and again at a keep-alive rate while the sticks are held
//! still (evdev reports changes only; the solver's watchdog wants a steady stream).

use super::events::{self, InputEvent};
use super::mapping::{Mapper, Mapping, Pattern};
use crate::BridgeError;
use crate::gaps::{self, GapClock};
use crate::publish::{CommandPublisher, CommandSample};
use crate::status::Reporter;
use sim_ipc::CommandSource;
use sim_ipc::signals;
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

struct Opts {
    mapping: Option<PathBuf>,
    pattern: Option<Pattern>,
    recorded: Vec<(String, PathBuf)>,
    devices: Vec<(String, PathBuf)>,
    fast: bool,
    max_gap_s: f64,
    prefix: String,
    keepalive_hz: f64,
    status_s: f64,
    seconds: Option<f64>,
    quiet: bool,
}

/// `io-bridge joystick`.
pub fn main(a: crate::cli::JoystickArgs) -> Result<(), BridgeError> {
    if a.list {
        return list();
    }
    let o = Opts {
        mapping: a.mapping,
        pattern: a.pattern.map(|p| match p {
            crate::cli::PatternArg::Iso => Pattern::Iso,
            crate::cli::PatternArg::Sae => Pattern::Sae,
        }),
        recorded: a.recorded,
        devices: a.device,
        fast: a.fast,
        max_gap_s: a.max_gap_s,
        prefix: a.prefix,
        keepalive_hz: a.keepalive_hz,
        status_s: a.status_s,
        seconds: a.seconds,
        quiet: a.quiet,
    };
    let path = o.mapping.clone().ok_or(BridgeError::Missing {
        command: "io-bridge joystick",
        what: "--mapping is required",
        help: "io-bridge joystick --help",
    })?;
    let text = gaps::check_regular(&path)
        .and_then(|()| std::fs::read_to_string(&path))
        .map_err(|error| BridgeError::Read {
            path: path.clone(),
            error,
        })?;
    let mapping = Mapping::parse(&text, &path.display().to_string(), o.pattern)?;
    signals::install()?;
    if o.recorded.is_empty() {
        run_live(&o, mapping)
    } else {
        run_recorded(&o, mapping)
    }
}

fn list() -> Result<(), BridgeError> {
    let mut n = 0;
    for (path, dev) in evdev::enumerate() {
        n += 1;
        println!("{}  \"{}\"", path.display(), dev.name().unwrap_or("?"));
    }
    if n == 0 {
        println!(
            "no evdev devices readable (is /dev/input there, and are you in the input group?)"
        );
    }
    Ok(())
}

fn device_index(mapping: &Mapping, id: &str) -> Result<usize, BridgeError> {
    mapping
        .devices
        .iter()
        .position(|d| d.id == id)
        .ok_or_else(|| BridgeError::UnknownDevice { id: id.to_owned() })
}

/// Replays recorded streams merged in time order.
fn run_recorded(o: &Opts, mapping: Mapping) -> Result<(), BridgeError> {
    let mut all: Vec<(usize, InputEvent)> = Vec::new();
    for (id, path) in &o.recorded {
        let dev = device_index(&mapping, id)?;
        let bytes = gaps::check_regular(path)
            .and_then(|()| std::fs::read(path))
            .map_err(|error| BridgeError::File {
                path: path.clone(),
                error,
            })?;
        let (evs, tail) = events::parse_stream(&bytes);
        if tail != 0 && !o.quiet {
            tracing::warn!(
                "io-bridge joystick: {}: {tail} trailing bytes are not a whole input_event (24 bytes), ignored",
                path.display()
            );
        }
        all.extend(evs.into_iter().map(|e| (dev, e)));
    }
    all.sort_by_key(|(_, e)| e.time_us);
    for a in &mapping.axes {
        if a.range.is_none() {
            return Err(BridgeError::NoAxisRange {
                axis: a.code_name.clone(),
                device: mapping.devices[a.device].id.clone(),
            });
        }
    }
    let mut publisher =
        CommandPublisher::new(&o.prefix, "io_bridge_joystick", CommandSource::Replay)?;
    let mut mapper = Mapper::new(mapping);
    let neutral = CommandSample::neutral(mapper.mapping.throttle);
    let start = Instant::now();
    let deadline = gaps::deadline(start, o.seconds);
    let keepalive = (o.keepalive_hz > 0.0).then(|| Duration::from_secs_f64(1.0 / o.keepalive_hz));
    let mut last_pub = Instant::now();
    let mut report = Reporter::new("io-bridge joystick", o.quiet);
    let mut clock = GapClock::new(o.max_gap_s);
    for (dev, e) in &all {
        if gaps::should_stop(deadline) {
            break;
        }
        if !o.fast {
            let (due, stale) = clock.at(e.time_us);
            // A stale input is not a held stick: neutral for the (shortened) gap.
            if let Some(g) = stale {
                report.note(&format!(
                    "{:.3} s without events in the recording (more than --max-gap-s {}): a \
                     stale input, replayed as {} s of neutral",
                    g.recorded_s, o.max_gap_s, g.replayed_s
                ));
                last_pub = Instant::now();
                if let Err(err) = publisher.publish(&neutral) {
                    report.problem("publish", &err.to_string());
                }
            }
            let hold = if stale.is_some() {
                Some(neutral)
            } else {
                publisher.last().copied()
            };
            let until = start.checked_add(due).unwrap_or(start);
            let slice = keepalive.unwrap_or(gaps::SLICE);
            let on_time = gaps::wait_until(until, deadline, slice, || {
                if let (Some(k), Some(s)) = (keepalive, hold)
                    && last_pub.elapsed() >= k
                {
                    last_pub = Instant::now();
                    if let Err(err) = publisher.publish(&s) {
                        report.problem("publish", &err.to_string());
                    }
                }
            });
            if !on_time {
                break;
            }
        }
        if let Some(s) = mapper.on_event(*dev, e) {
            last_pub = Instant::now();
            if let Err(err) = publisher.publish(&s) {
                report.problem("publish", &err.to_string());
            }
        }
    }
    let _ = publisher.publish(&CommandSample::neutral(mapper.mapping.throttle));
    summary(o, &mapper, &publisher);
    Ok(())
}

fn summary(o: &Opts, mapper: &Mapper, publisher: &CommandPublisher) {
    if o.quiet {
        return;
    }
    let c = mapper.counters;
    println!(
        "io-bridge joystick: {} events, {} reports, {} out of range (clamped), {} unmapped, {} dropped (SYN_DROPPED), {} commands published",
        c.events,
        c.reports,
        c.out_of_range,
        c.unmapped,
        c.dropped,
        publisher.published()
    );
}

struct Live {
    dev: Option<evdev::Device>,
    path: Option<PathBuf>,
}

fn find_device(
    spec: &super::mapping::DeviceSpec,
    forced: Option<&Path>,
) -> Result<(PathBuf, evdev::Device), BridgeError> {
    if let Some(p) = forced
        .map(Path::to_path_buf)
        .or_else(|| spec.path.as_ref().map(PathBuf::from))
    {
        let d = evdev::Device::open(&p).map_err(|error| BridgeError::File {
            path: p.clone(),
            error,
        })?;
        return Ok((p, d));
    }
    let name = spec.name.as_deref().unwrap_or("");
    let mut found: Vec<(PathBuf, evdev::Device)> = evdev::enumerate()
        .filter(|(_, d)| d.name() == Some(name))
        .collect();
    found.sort_by(|a, b| a.0.cmp(&b.0));
    let n = found.len();
    if spec.index >= n {
        return Err(BridgeError::NoDevice {
            name: name.to_owned(),
            index: spec.index,
            found: n,
        });
    }
    Ok(found.swap_remove(spec.index))
}

fn run_live(o: &Opts, mut mapping: Mapping) -> Result<(), BridgeError> {
    let mut publisher =
        CommandPublisher::new(&o.prefix, "io_bridge_joystick", CommandSource::Joystick)?;
    let mut report = Reporter::new("io-bridge joystick", o.quiet);
    let n = mapping.devices.len();
    let mut live: Vec<Live> = (0..n)
        .map(|_| Live {
            dev: None,
            path: None,
        })
        .collect();
    let file_ranges: Vec<Option<(i32, i32)>> = mapping.axes.iter().map(|a| a.range).collect();
    let mut mapper = Mapper::new(mapping.clone());
    let start = Instant::now();
    let mut next_try = Instant::now();
    let keepalive = (o.keepalive_hz > 0.0).then(|| Duration::from_secs_f64(1.0 / o.keepalive_hz));
    let mut last_pub = Instant::now();
    let mut next_status = Instant::now();
    loop {
        if signals::stop_requested()
            || o.seconds
                .is_some_and(|s| start.elapsed().as_secs_f64() >= s)
        {
            break;
        }
        if Instant::now() >= next_try && live.iter().any(|l| l.dev.is_none()) {
            next_try = Instant::now() + Duration::from_secs(1);
            for i in 0..n {
                if live[i].dev.is_some() {
                    continue;
                }
                let forced = o
                    .devices
                    .iter()
                    .find(|(id, _)| *id == mapping.devices[i].id)
                    .map(|(_, p)| p.as_path());
                match find_device(&mapping.devices[i], forced) {
                    Ok((p, d)) => {
                        if let Err(e) = d.set_nonblocking(true) {
                            report.note(&format!("{}: cannot set non-blocking: {e}", p.display()));
                            continue;
                        }
                        // Axis ranges the file leaves open come from the device.
                        if let Ok(info) = d.get_absinfo() {
                            for (code, ai) in info {
                                for (k, a) in mapping.axes.iter_mut().enumerate() {
                                    if a.device == i && a.code == code.0 && file_ranges[k].is_none()
                                    {
                                        a.range = Some((ai.minimum(), ai.maximum()));
                                    }
                                }
                            }
                        }
                        let missing: Vec<&str> = mapping
                            .axes
                            .iter()
                            .filter(|a| a.device == i && a.range.is_none())
                            .map(|a| a.code_name.as_str())
                            .collect();
                        if !missing.is_empty() {
                            return Err(BridgeError::MissingAxes {
                                path: p,
                                axes: missing.iter().map(|a| a.to_string()).collect(),
                            });
                        }
                        let raw_state = mapper.clone();
                        mapper = Mapper::new(mapping.clone());
                        mapper.counters = raw_state.counters;
                        report.note(&format!(
                            "device '{}' connected: {} \"{}\"",
                            mapping.devices[i].id,
                            p.display(),
                            d.name().unwrap_or("?")
                        ));
                        live[i] = Live {
                            dev: Some(d),
                            path: Some(p),
                        };
                    }
                    Err(e) => report.problem(
                        "connect",
                        &format!(
                            "device '{}': {e}; retrying every second",
                            mapping.devices[i].id
                        ),
                    ),
                }
            }
        }
        let mut fds: Vec<libc::pollfd> = Vec::with_capacity(n);
        let mut idx = Vec::with_capacity(n);
        for (i, l) in live.iter().enumerate() {
            if let Some(d) = &l.dev {
                fds.push(libc::pollfd {
                    fd: d.as_raw_fd(),
                    events: libc::POLLIN,
                    revents: 0,
                });
                idx.push(i);
            }
        }
        if fds.is_empty() {
            std::thread::sleep(Duration::from_millis(5));
        } else {
            // SAFETY: a valid array of pollfds.
            unsafe { libc::poll(fds.as_mut_ptr(), fds.len() as libc::nfds_t, 5) };
        }
        for (k, &i) in idx.iter().enumerate() {
            if fds[k].revents == 0 {
                continue;
            }
            let mut gone: Option<String> = None;
            let mut got: Vec<InputEvent> = Vec::new();
            if let Some(d) = live[i].dev.as_mut() {
                match d.fetch_events() {
                    Ok(evs) => {
                        for ev in evs {
                            let time_us = ev
                                .timestamp()
                                .duration_since(std::time::UNIX_EPOCH)
                                .map_or(0, |t| t.as_micros() as i64);
                            got.push(InputEvent {
                                time_us,
                                kind: ev.event_type().0,
                                code: ev.code(),
                                value: ev.value(),
                            });
                        }
                    }
                    Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {}
                    Err(e) => gone = Some(e.to_string()),
                }
            }
            for e in &got {
                if let Some(s) = mapper.on_event(i, e) {
                    last_pub = Instant::now();
                    if let Err(err) = publisher.publish(&s) {
                        report.problem("publish", &err.to_string());
                    }
                }
            }
            if let Some(why) = gone {
                // Unplugged: neutral at once, then reconnect attempts.
                mapper.reset_device(i);
                let _ = publisher.publish(&CommandSample::neutral(mapper.mapping.throttle));
                last_pub = Instant::now();
                report.note(&format!(
                    "device '{}' ({}) disappeared: {why}; neutral sent, reconnecting",
                    mapping.devices[i].id,
                    live[i]
                        .path
                        .as_ref()
                        .map_or(String::new(), |p| p.display().to_string())
                ));
                live[i] = Live {
                    dev: None,
                    path: None,
                };
            }
        }
        let all_up = live.iter().all(|l| l.dev.is_some());
        if let Some(k) = keepalive
            && last_pub.elapsed() >= k
        {
            last_pub = Instant::now();
            let s = if all_up {
                mapper.sample()
            } else {
                CommandSample::neutral(mapper.mapping.throttle)
            };
            if let Err(err) = publisher.publish(&s) {
                report.problem("publish", &err.to_string());
            }
        }
        if o.status_s > 0.0 && Instant::now() >= next_status {
            next_status = Instant::now() + Duration::from_secs_f64(o.status_s);
            let up = live.iter().filter(|l| l.dev.is_some()).count();
            let c = mapper.counters;
            report.status(&format!(
                "devices {up}/{n} connected | events {} reports {} out of range {} | published {}",
                c.events,
                c.reports,
                c.out_of_range,
                publisher.published()
            ));
        }
    }
    let _ = publisher.publish(&CommandSample::neutral(mapper.mapping.throttle));
    summary(o, &mapper, &publisher);
    Ok(())
}
