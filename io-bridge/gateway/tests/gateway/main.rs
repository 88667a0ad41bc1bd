//! The gateway's tests, one binary: two hosts on one machine (two network namespaces joined
//! by a veth pair, each with its own iceoryx2 root), the real solver and two real gateways
//! over mutual TLS, the test's own iceoryx2 client on the far side, a Python Zenoh
//! subscriber. Where namespaces cannot be made (no root, no `ip`), both sides run on the
//! loopback interface with separate iceoryx2 roots, and the test says so.

mod cabin;

mod support {
    pub use sim_testkit::process::*;
    use std::path::{Path, PathBuf};
    use std::process::Command;

    /// The `gateway` binary of this package.
    pub const GATEWAY: &str = env!("CARGO_BIN_EXE_gateway");

    pub fn crate_dir() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
    }

    fn ip(args: &[&str]) -> Result<(), String> {
        let out = Command::new("ip")
            .args(args)
            .output()
            .map_err(|e| format!("ip {}: {e}", args.join(" ")))?;
        if out.status.success() {
            Ok(())
        } else {
            Err(format!(
                "ip {}: {}",
                args.join(" "),
                String::from_utf8_lossy(&out.stderr).trim()
            ))
        }
    }

    /// Host A (the solver's) and host B (the remote one): two network namespaces joined by
    /// a veth pair with the addresses 10.213.N.1 and .2, removed when dropped; or, where
    /// they cannot be made, both on the loopback interface (`why_loopback` says why).
    pub struct Net {
        ns: Option<(String, String)>,
        veth_a: String,
        pub addr_a: String,
        pub why_loopback: Option<String>,
    }

    impl Net {
        pub fn new(tag: &str) -> Net {
            let id = std::process::id() % 10000;
            let (na, nb) = (format!("simgw{id}{tag}a"), format!("simgw{id}{tag}b"));
            let (va, vb) = (format!("sgw{id}{tag}a"), format!("sgw{id}{tag}b"));
            let subnet = 1 + (id % 250);
            let addr_a = format!("10.213.{subnet}.1");
            let addr_b = format!("10.213.{subnet}.2");
            let made = (|| {
                ip(&["netns", "add", &na])?;
                ip(&["netns", "add", &nb])?;
                ip(&["link", "add", &va, "type", "veth", "peer", "name", &vb])?;
                ip(&["link", "set", &va, "netns", &na])?;
                ip(&["link", "set", &vb, "netns", &nb])?;
                ip(&[
                    "-n",
                    &na,
                    "addr",
                    "add",
                    &format!("{addr_a}/24"),
                    "dev",
                    &va,
                ])?;
                ip(&[
                    "-n",
                    &nb,
                    "addr",
                    "add",
                    &format!("{addr_b}/24"),
                    "dev",
                    &vb,
                ])?;
                for (n, v) in [(&na, &va), (&nb, &vb)] {
                    ip(&["-n", n, "link", "set", "lo", "up"])?;
                    ip(&["-n", n, "link", "set", v, "up"])?;
                }
                Ok::<(), String>(())
            })();
            match made {
                Ok(()) => Net {
                    ns: Some((na, nb)),
                    veth_a: va,
                    addr_a,
                    why_loopback: None,
                },
                Err(why) => {
                    let _ = ip(&["netns", "del", &na]);
                    let _ = ip(&["netns", "del", &nb]);
                    eprintln!(
                        "NOTE: no network namespaces ({why}): both hosts run on the loopback \
                         interface with separate iceoryx2 roots"
                    );
                    Net {
                        ns: None,
                        veth_a: String::new(),
                        addr_a: "127.0.0.1".to_owned(),
                        why_loopback: Some(why),
                    }
                }
            }
        }

        /// `exe args` on host A (`side_a`) or B.
        pub fn command(&self, side_a: bool, exe: &str, args: &[&str]) -> (String, Vec<String>) {
            match &self.ns {
                Some((a, b)) => {
                    let mut v = vec![
                        "netns".to_owned(),
                        "exec".to_owned(),
                        if side_a { a.clone() } else { b.clone() },
                        exe.to_owned(),
                    ];
                    v.extend(args.iter().map(|s| s.to_string()));
                    ("ip".to_owned(), v)
                }
                None => (exe.to_owned(), args.iter().map(|s| s.to_string()).collect()),
            }
        }

        /// Takes host A's end of the link down or up (namespaces only).
        pub fn link(&self, up: bool) {
            if let Some((a, _)) = &self.ns {
                ip(&[
                    "-n",
                    a,
                    "link",
                    "set",
                    &self.veth_a,
                    if up { "up" } else { "down" },
                ])
                .expect("veth up/down");
            }
        }

        /// Puts a netem queue (`tc qdisc ... netem SPEC`) on host A's end of the link;
        /// `Err` says why not (no namespaces, no `tc`, no netem in the kernel).
        pub fn netem(&self, spec: &str) -> Result<(), String> {
            let Some((a, _)) = &self.ns else {
                return Err("no namespaces (loopback)".to_owned());
            };
            let mut args = vec![
                "-n",
                a,
                "qdisc",
                "add",
                "dev",
                &self.veth_a,
                "root",
                "netem",
            ];
            args.extend(spec.split_whitespace());
            let out = Command::new("tc")
                .args(&args)
                .output()
                .map_err(|e| format!("tc: {e}"))?;
            if out.status.success() {
                Ok(())
            } else {
                Err(format!(
                    "tc {}: {}",
                    args.join(" "),
                    String::from_utf8_lossy(&out.stderr).trim()
                ))
            }
        }

        pub fn netem_off(&self) {
            if let Some((a, _)) = &self.ns {
                let _ = Command::new("tc")
                    .args(["-n", a, "qdisc", "del", "dev", &self.veth_a, "root"])
                    .output();
            }
        }

        pub fn namespaces(&self) -> bool {
            self.ns.is_some()
        }
    }

    impl Drop for Net {
        fn drop(&mut self) {
            if let Some((a, b)) = &self.ns {
                let _ = ip(&["netns", "del", a]);
                let _ = ip(&["netns", "del", b]);
            }
        }
    }

    /// A process on host A or B; `iox` names host A's iceoryx2 config (B uses the
    /// workspace's, as this test process does).
    pub fn spawn_on(
        net: &Net,
        side_a: bool,
        name: &str,
        exe: &str,
        args: &[&str],
        iox: Option<&Path>,
    ) -> Proc {
        let (exe, args) = net.command(side_a, exe, args);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let iox = iox.map(Path::to_path_buf);
        Proc::spawn_with(name, exe, &args, move |cmd| {
            if let Some(p) = iox {
                cmd.env("SIM_IOX2_CONFIG", p);
            }
        })
    }

    /// An iceoryx2 config of its own (another root path and shared-memory prefix): nothing
    /// passes through shared memory between the two hosts.
    pub fn iox_config(tag: &str) -> PathBuf {
        let base = std::fs::read_to_string(workspace_root().join("config/iceoryx2.toml"))
            .expect("config/iceoryx2.toml");
        let root = std::env::temp_dir().join(format!("iceoryx2_{tag}_{}/", std::process::id()));
        let shm = format!("iox2{tag}{}_", std::process::id());
        let text = base
            .replacen(
                "root-path = \"/tmp/iceoryx2/\"",
                &format!("root-path = \"{}\"", root.display()),
                1,
            )
            .replacen("prefix = \"iox2_\"", &format!("prefix = \"{shm}\""), 1);
        assert_ne!(
            text, base,
            "config/iceoryx2.toml changed its root-path/prefix lines"
        );
        let p = temp_file(&format!("iox_{tag}.toml"));
        std::fs::write(&p, text).expect("write iceoryx2 config");
        p
    }

    /// A free TCP port on this host (for the loopback case; namespaces have their own).
    pub fn free_port() -> u16 {
        std::net::TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .map(|a| a.port())
            .expect("free port")
    }

    /// Throwaway certificates from the shipped script: CA, `solver-pc` (for `addr`) and
    /// the clients named.
    pub fn certs(addr: &str, clients: &[&str]) -> PathBuf {
        let dir = temp_file("certs");
        let _ = std::fs::remove_dir_all(&dir);
        let mut args = vec![
            crate_dir()
                .join("scripts/gen-certs.sh")
                .display()
                .to_string(),
            dir.display().to_string(),
            addr.to_owned(),
        ];
        args.extend(clients.iter().map(|s| s.to_string()));
        let out = Command::new("bash").args(&args).output().expect("bash");
        assert!(out.status.success(), "gen-certs.sh: {}", output_text(&out));
        dir
    }
}
