//! A domain: the iceoryx2 prefix `flexhil_<domain>_` under which one run's services, nodes and
//! shared memory live, and the rules that keep runs from harming each other.
//!
//! - A domain with a live node is in use: [`live_nodes`] names its processes, and the launcher
//!   refuses to start a run there.
//! - Clean-up ([`clean`]) asks iceoryx2 which nodes are dead and removes only their resources;
//!   the domain's remaining files (the `global_mgmt` counter, sockets, tags) are removed only
//!   when no node of the domain is alive any more.
//! - A domain file owned by another user (planted first to block or spy on the domain) is
//!   refused ([`check_owner`]), and the node-id counter iceoryx2 creates world-writable is made
//!   owner-only ([`secure`]).

use iceoryx2::node::{NodeListFailure, NodeState, NodeView};
use iceoryx2::prelude::*;
use std::fmt;
use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};

/// Why a domain name was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DomainError {
    /// Only ASCII letters, digits, `-` and `_`, 1 to 32 characters.
    #[error("domain {0:?}: allowed are 1 to 32 ASCII letters, digits, '-' and '_'")]
    Invalid(String),
    /// A file of the domain belongs to another user.
    #[error(
        "domain {domain}: {path} belongs to uid {owner_uid}, not to you (uid {own_uid}): \
         another user holds this domain; pick another --domain"
    )]
    NotOwned {
        /// The domain.
        domain: String,
        /// The file.
        path: PathBuf,
        /// Its owner.
        owner_uid: u32,
        /// The caller's effective uid.
        own_uid: u32,
    },
    /// iceoryx2's root folder (its services, nodes, sockets) belongs to another user, who
    /// could watch and remove a run's files unseen.
    #[error(
        "{path} belongs to uid {owner_uid}, not to you (uid {own_uid}): iceoryx2's folder of \
         services and nodes must be yours; remove it (as its owner or root) and run again"
    )]
    RootNotOwned {
        /// The folder.
        path: PathBuf,
        /// Its owner.
        owner_uid: u32,
        /// The caller's effective uid.
        own_uid: u32,
    },
    /// iceoryx2 could not list the domain's nodes.
    #[error("domain {domain}: listing its nodes: {}", list_failure(source))]
    List {
        /// The domain.
        domain: String,
        /// iceoryx2's error.
        source: NodeListFailure,
    },
}

/// iceoryx2's failure to list a domain's nodes, in words (its own Display prints the
/// variant's Debug name).
fn list_failure(e: &NodeListFailure) -> &'static str {
    match e {
        NodeListFailure::InsufficientPermissions => "no permission to read them",
        NodeListFailure::Interrupt => "interrupted by a signal",
        NodeListFailure::InternalError => {
            "iceoryx2 failed internally (a bug or a misconfigured system)"
        }
    }
}

/// The iceoryx2 prefix of a domain: `flexhil_<domain>_`.
///
/// ```
/// use flexhil_wire::{domain_prefix, DomainError};
///
/// assert_eq!(domain_prefix("bench-2").unwrap(), "flexhil_bench-2_");
/// for bad in ["", "a/b", "../up", &"x".repeat(33)] {
///     assert!(matches!(domain_prefix(bad), Err(DomainError::Invalid(_))), "{bad:?}");
/// }
/// ```
pub fn domain_prefix(domain: &str) -> Result<String, DomainError> {
    let ok = !domain.is_empty()
        && domain.len() <= 32
        && domain
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_');
    if ok {
        Ok(format!("flexhil_{domain}_"))
    } else {
        Err(DomainError::Invalid(domain.to_string()))
    }
}

/// The iceoryx2 configuration of a domain: the default with the domain's prefix.
pub fn domain_config(domain: &str) -> Result<Config, DomainError> {
    let prefix = domain_prefix(domain)?;
    let mut c = Config::default();
    c.global.prefix =
        FileName::new(prefix.as_bytes()).map_err(|_| DomainError::Invalid(domain.to_string()))?;
    Ok(c)
}

/// A live node of a domain.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LiveNode {
    /// Its process.
    pub pid: i32,
    /// The node's name (`plant`, `controller`, … for flexhil's processes).
    pub name: String,
    /// The process's executable.
    pub executable: String,
}

impl std::fmt::Display for LiveNode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "pid {} ({}, node {:?})",
            self.pid, self.executable, self.name
        )
    }
}

/// What [`clean`] did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Cleanup {
    /// The domain cleaned.
    pub domain: String,
    /// Dead nodes whose resources iceoryx2 removed.
    pub dead_nodes: usize,
    /// Files removed once no node was alive.
    pub files: usize,
    /// Nodes still alive: their files were left alone.
    pub live: Vec<LiveNode>,
    /// Files under the domain's prefix that are still there after the clean-up, with their
    /// owner's uid: another user's (planted, not ours to remove) or not iceoryx2's. While one
    /// is there, `flexhil run` refuses the domain (another user's) or it is simply left.
    pub kept: Vec<(PathBuf, u32)>,
}

impl DomainError {
    /// 2: the domain given is refused (bad input).
    pub fn exit_code(&self) -> u8 {
        2
    }
}

impl flexhil_rt::Outcome for Cleanup {
    /// 0 when nothing of the domain is left, 1 when a live process kept its files or a file
    /// that is not ours was left.
    fn exit_code(&self) -> u8 {
        u8::from(!self.live.is_empty() || !self.kept.is_empty())
    }

    /// On stdout when nothing is left; a domain in use (its files left alone) on stderr.
    fn print(
        &self,
        stdout: &mut dyn std::io::Write,
        stderr: &mut dyn std::io::Write,
    ) -> std::io::Result<()> {
        match self.live.is_empty() && self.kept.is_empty() {
            true => writeln!(stdout, "{self}"),
            false => writeln!(stderr, "{self}"),
        }
    }
}

impl fmt::Display for Cleanup {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.live.is_empty() && self.kept.is_empty() {
            return write!(
                f,
                "domain {}: {} dead nodes and {} files removed; nothing of it is left",
                self.domain, self.dead_nodes, self.files
            );
        }
        if self.live.is_empty() {
            // SAFETY: geteuid has no preconditions.
            let own_uid = unsafe { libc::geteuid() };
            let kept: Vec<String> = self
                .kept
                .iter()
                .map(|(p, uid)| match *uid == own_uid {
                    true => format!(
                        "{} (yours, not an iceoryx2 file: remove it by hand)",
                        p.display()
                    ),
                    false => format!(
                        "{} (uid {uid}'s, not yours: `flexhil run` refuses the domain while it is \
                         there; its owner or root removes it)",
                        p.display()
                    ),
                })
                .collect();
            return write!(
                f,
                "domain {}: {} dead nodes and {} files removed; {} files kept: {}",
                self.domain,
                self.dead_nodes,
                self.files,
                kept.len(),
                kept.join(", ")
            );
        }
        let live: Vec<String> = self.live.iter().map(|n| n.to_string()).collect();
        write!(
            f,
            "domain {} is in use by {}: {} dead nodes removed, its files left alone",
            self.domain,
            live.join(", "),
            self.dead_nodes
        )
    }
}

fn each_node(domain: &str, mut f: impl FnMut(NodeState<ipc::Service>)) -> Result<(), DomainError> {
    let config = domain_config(domain)?;
    Node::<ipc::Service>::list(&config, |state| {
        f(state);
        CallbackProgression::Continue
    })
    .map_err(|source| DomainError::List {
        domain: domain.to_string(),
        source,
    })
}

fn live_of(view: &impl NodeView) -> LiveNode {
    match view.details() {
        Some(d) => LiveNode {
            pid: d.process_id().value(),
            name: d.name().as_str().to_string(),
            executable: d.executable().to_string(),
        },
        None => LiveNode {
            pid: 0,
            name: String::new(),
            executable: "?".into(),
        },
    }
}

/// The domain's live nodes other than this process's own.
pub fn live_nodes(domain: &str) -> Result<Vec<LiveNode>, DomainError> {
    let me = std::process::id() as i32;
    let mut live = Vec::new();
    each_node(domain, |s| {
        if let NodeState::Alive(v) = s {
            let n = live_of(&v);
            if n.pid != me {
                live.push(n);
            }
        }
    })?;
    Ok(live)
}

/// Remove what dead nodes of the domain left (iceoryx2 tells them apart from live ones), then,
/// if no node is alive (this process's own nodes count: drop them first), every remaining file
/// of the domain.
pub fn clean(domain: &str) -> Result<Cleanup, DomainError> {
    let prefix = domain_prefix(domain)?;
    let mut out = Cleanup {
        domain: domain.to_string(),
        ..Cleanup::default()
    };
    let mut dead = Vec::new();
    each_node(domain, |s| match s {
        NodeState::Alive(v) => out.live.push(live_of(&v)),
        NodeState::Dead(v) => dead.push(v),
        NodeState::Inaccessible(_) | NodeState::Undefined(_) => {}
    })?;
    for v in dead {
        if v.try_remove_stale_resources().is_ok() {
            out.dead_nodes += 1;
        }
    }
    if out.live.is_empty() {
        for p in files_with_prefix(&prefix) {
            if std::fs::remove_file(&p).is_ok() {
                out.files += 1;
            }
        }
        remove_empty_node_dirs();
        out.kept = left_under(&prefix);
    }
    Ok(out)
}

/// The files of `/dev/shm` whose names start with the domain's prefix, with their owners:
/// what a clean-up could not or would not remove. A longer domain's file (`a_b`'s for `a`)
/// is that domain's, not this one's, unless another user owns it: [`check_owner`] refuses
/// the domain for any such file, so the clean-up names it too.
fn left_under(prefix: &str) -> Vec<(PathBuf, u32)> {
    // SAFETY: geteuid has no preconditions.
    let own_uid = unsafe { libc::geteuid() };
    let mut shm = Vec::new();
    starting_with(Path::new("/dev/shm"), prefix, &mut shm);
    shm.into_iter()
        .filter_map(|p| std::fs::symlink_metadata(&p).ok().map(|m| (p, m.uid())))
        .filter(|(p, uid)| {
            *uid != own_uid
                || !of_longer_domain(&p.file_name().unwrap_or_default().to_string_lossy(), prefix)
        })
        .collect()
}

/// Whether `name`, which starts with `prefix`, is an iceoryx2 file of a longer domain whose
/// prefix starts with it (domain `a_b` of domain `a`): that one's, not ours to report. The
/// longer domain must be a valid one (at most 32 characters: an iceoryx2 hash after our prefix
/// is not a domain's name).
fn of_longer_domain(name: &str, prefix: &str) -> bool {
    let start = "flexhil_".len();
    name.match_indices('_').any(|(i, _)| {
        i + 1 > prefix.len()
            && domain_prefix(&name[start..i]).is_ok()
            && of_domain(name, &name[..=i])
    })
}

/// Every file of a domain: shared memory, sockets, service and node tags.
pub fn files(domain: &str) -> Vec<PathBuf> {
    match domain_prefix(domain) {
        Ok(p) => files_with_prefix(&p),
        Err(_) => Vec::new(),
    }
}

/// iceoryx2's root folder (sockets, `services/`, `nodes/<id>/`).
fn root_dir() -> PathBuf {
    // without the trailing slash, for messages
    PathBuf::from(Config::default().global.root_path().to_string())
        .components()
        .collect()
}

/// Whether the file `name` is one of the domain whose prefix is `prefix`, exactly: the prefix
/// of domain `a` (`flexhil_a_`) is also the start of every file of a domain `a_b`, so what
/// follows it must be an iceoryx2 name: a 40-digit hex hash (`<hash>.service`,
/// `<hash>_<id>.data`, …), or a number or `node` followed by a dot (`<id>.port_tag`,
/// `<id>.event`, `node.details`, `<id>.node_monitor`). A domain's own name cannot start like
/// that after another's prefix (it is at most 32 characters, and `x_<digits>.` or `x_node.`
/// would need the `x` part to be empty).
pub fn of_domain(name: &str, prefix: &str) -> bool {
    let Some(rest) = name.strip_prefix(prefix) else {
        return false;
    };
    let end = rest.find(['_', '.']).unwrap_or(rest.len());
    let (seg, next) = (&rest[..end], rest[end..].chars().next());
    let hash = seg.len() == 40 && seg.bytes().all(|b| b.is_ascii_hexdigit());
    let id = !seg.is_empty() && seg.bytes().all(|b| b.is_ascii_digit()) && next == Some('.');
    hash || id || (seg == "node" && next == Some('.'))
}

fn matching(dir: &Path, prefix: &str, out: &mut Vec<PathBuf>) {
    matching_if(dir, out, |name| of_domain(name, prefix));
}

/// Every file that merely starts with the prefix: for refusing (another user's file, planted
/// under any name, refuses the domain), never for removing.
fn starting_with(dir: &Path, prefix: &str, out: &mut Vec<PathBuf>) {
    matching_if(dir, out, |name| name.starts_with(prefix));
}

fn matching_if(dir: &Path, out: &mut Vec<PathBuf>, keep: impl Fn(&str) -> bool) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let is_file = e.file_type().is_ok_and(|t| !t.is_dir());
        if is_file && keep(&e.file_name().to_string_lossy()) {
            out.push(e.path());
        }
    }
}

fn files_with_prefix(prefix: &str) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let root = root_dir();
    matching(Path::new("/dev/shm"), prefix, &mut out);
    matching(&root, prefix, &mut out);
    matching(&root.join("services"), prefix, &mut out);
    // the node monitors lie in nodes/ itself, the details and tags in nodes/<id>/
    matching(&root.join("nodes"), prefix, &mut out);
    if let Ok(nodes) = std::fs::read_dir(root.join("nodes")) {
        for n in nodes.flatten() {
            matching(&n.path(), prefix, &mut out);
        }
    }
    out
}

/// How long a node folder must have stood unchanged before a clean-up removes it empty:
/// iceoryx2 makes a node's folder and then its files, so a folder another run's process is
/// creating at this moment is empty for a few microseconds and must not be taken from it.
const EMPTY_NODE_DIR_AGE: std::time::Duration = std::time::Duration::from_secs(10);

/// A node folder left empty once its domain's files are gone (folders of any domain are
/// alike, so only one that has stood empty a while, not one being made now).
fn remove_empty_node_dirs() {
    if let Ok(nodes) = std::fs::read_dir(root_dir().join("nodes")) {
        for n in nodes.flatten() {
            let settled = n
                .metadata()
                .and_then(|m| m.modified())
                .ok()
                .and_then(|t| t.elapsed().ok())
                .is_some_and(|age| age >= EMPTY_NODE_DIR_AGE);
            if settled {
                // fails, harmlessly, for every folder that still holds files
                let _ = std::fs::remove_dir(n.path());
            }
        }
    }
}

/// Refuse an iceoryx2 root folder (or its `services/`, `nodes/`) that another user made:
/// whoever owns it can read and remove every run's service and node files.
pub fn check_root(root: &Path) -> Result<(), DomainError> {
    // SAFETY: geteuid has no preconditions.
    let own_uid = unsafe { libc::geteuid() };
    for path in [
        root.to_path_buf(),
        root.join("services"),
        root.join("nodes"),
    ] {
        if let Ok(m) = std::fs::symlink_metadata(&path) {
            if m.uid() != own_uid {
                return Err(DomainError::RootNotOwned {
                    path,
                    owner_uid: m.uid(),
                    own_uid,
                });
            }
        }
    }
    Ok(())
}

/// Refuse a domain whose shared memory another user created, or whose iceoryx2 root folder
/// belongs to another user.
pub fn check_owner(domain: &str) -> Result<(), DomainError> {
    let prefix = domain_prefix(domain)?;
    check_root(&root_dir())?;
    // SAFETY: geteuid has no preconditions.
    let own_uid = unsafe { libc::geteuid() };
    let mut shm = Vec::new();
    starting_with(Path::new("/dev/shm"), &prefix, &mut shm);
    for path in shm {
        if let Ok(m) = std::fs::metadata(&path) {
            if m.uid() != own_uid {
                return Err(DomainError::NotOwned {
                    domain: domain.to_string(),
                    path,
                    owner_uid: m.uid(),
                    own_uid,
                });
            }
        }
    }
    Ok(())
}

/// Make the domain's files that others could write (iceoryx2 creates its node-id counter
/// `…global_mgmt` with mode 0666) owner-only: every process of a domain runs as one user.
pub fn secure(domain: &str) {
    let Ok(prefix) = domain_prefix(domain) else {
        return;
    };
    // SAFETY: geteuid has no preconditions.
    let own_uid = unsafe { libc::geteuid() };
    let mut shm = Vec::new();
    matching(Path::new("/dev/shm"), &prefix, &mut shm);
    for path in shm {
        if let Ok(m) = std::fs::metadata(&path) {
            let mode = m.permissions().mode();
            if m.uid() == own_uid && mode & 0o077 != 0 {
                let _ =
                    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(mode & 0o700));
            }
        }
    }
}

/// Remove every file of a domain, alive or not (tests that own the whole domain, after they
/// have reaped every process of it). Returns how many were removed.
pub fn remove_domain_files(domain: &str) -> std::io::Result<usize> {
    let n = clean(domain).map_err(std::io::Error::other)?;
    let mut removed = n.files;
    if !n.live.is_empty() {
        for p in files(domain) {
            if std::fs::remove_file(&p).is_ok() {
                removed += 1;
            }
        }
    }
    Ok(removed)
}

/// Files of a domain still in `/dev/shm` (the launcher's final check).
pub fn domain_files(domain: &str) -> Vec<PathBuf> {
    let Ok(prefix) = domain_prefix(domain) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    matching(Path::new("/dev/shm"), &prefix, &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_listing_is_said_in_words() {
        let e = DomainError::List {
            domain: "d".into(),
            source: NodeListFailure::InsufficientPermissions,
        };
        assert_eq!(
            e.to_string(),
            "domain d: listing its nodes: no permission to read them"
        );
    }

    #[test]
    fn a_longer_domains_files_are_not_this_ones() {
        let hash = "9204dd183d1c4d8e1ff592a30766ffa6765aa8b5";
        let other = format!("flexhil_a_b_{hash}_node.0_10_0.global_mgmt");
        assert!(of_longer_domain(&other, "flexhil_a_"));
        assert!(!of_longer_domain("flexhil_a_planted", "flexhil_a_"));
        let own = format!("flexhil_a_{hash}_node.0_10_0.global_mgmt");
        assert!(!of_longer_domain(&own, "flexhil_a_"));
    }

    #[test]
    fn a_live_node_is_seen_and_its_files_survive_clean_up() {
        let d = format!("dt{}a", std::process::id());
        let node = crate::ports::node(&d, "holder").unwrap();
        // our own node is not "another" live node
        assert!(live_nodes(&d).unwrap().is_empty());
        // but it is alive: clean-up leaves its files
        let c = clean(&d).unwrap();
        assert_eq!(c.live.len(), 1, "{c:?}");
        assert_eq!(c.live[0].name, "holder");
        assert_eq!(c.files, 0);
        assert!(!domain_files(&d).is_empty());
        drop(node);
        let c = clean(&d).unwrap();
        assert!(c.live.is_empty());
        assert!(files(&d).is_empty(), "{:?}", files(&d));
    }

    #[test]
    fn the_node_counter_is_owner_only() {
        let d = format!("dt{}b", std::process::id());
        let node = crate::ports::node(&d, "holder").unwrap();
        for p in domain_files(&d) {
            let mode = std::fs::metadata(&p).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode & 0o077, 0, "{} has mode {mode:o}", p.display());
        }
        check_owner(&d).unwrap();
        drop(node);
        clean(&d).unwrap();
    }

    #[test]
    fn a_domain_file_of_another_user_is_refused_naming_its_owner() {
        // SAFETY: geteuid has no preconditions.
        if unsafe { libc::geteuid() } != 0 {
            eprintln!("SKIPPED: needs root to plant a file owned by another user");
            return;
        }
        let d = format!("dt{}c", std::process::id());
        let planted = PathBuf::from(format!("/dev/shm/flexhil_{d}_planted"));
        std::fs::write(&planted, b"x").unwrap();
        std::os::unix::fs::chown(&planted, Some(65534), Some(65534)).unwrap();
        let e = crate::ports::node(&d, "victim").unwrap_err().to_string();
        assert!(e.contains("belongs to uid 65534"), "{e}");
        assert!(e.contains("pick another --domain"), "{e}");
        // clean-up does not remove it, and says so: never "nothing of it is left"
        let c = clean(&d).unwrap();
        assert_eq!(c.kept, vec![(planted.clone(), 65534)], "{c:?}");
        let said = c.to_string();
        assert!(
            said.contains("1 files kept") && said.contains("uid 65534's, not yours"),
            "{said}"
        );
        assert_eq!(flexhil_rt::Outcome::exit_code(&c), 1);
        std::fs::remove_file(&planted).unwrap();
        assert!(files(&d).is_empty());
    }

    #[test]
    fn another_users_file_named_as_a_longer_domains_is_named_by_the_clean_up_it_refuses() {
        // SAFETY: geteuid has no preconditions.
        if unsafe { libc::geteuid() } != 0 {
            eprintln!("SKIPPED: needs root to plant a file owned by another user");
            return;
        }
        let d = format!("dt{}l", std::process::id());
        // an iceoryx2 name of domain `<d>_x`, owned by another user
        let hash = "0123456789abcdef0123456789abcdef01234567";
        let planted = PathBuf::from(format!("/dev/shm/flexhil_{d}_x_{hash}.dynamic"));
        std::fs::write(&planted, b"x").unwrap();
        std::os::unix::fs::chown(&planted, Some(65534), Some(65534)).unwrap();
        let refused = check_owner(&d).unwrap_err().to_string();
        assert!(refused.contains("belongs to uid 65534"), "{refused}");
        let c = clean(&d).unwrap();
        assert_eq!(c.kept, vec![(planted.clone(), 65534)], "{c:?}");
        let said = c.to_string();
        assert!(!said.contains("nothing of it is left"), "{said}");
        assert!(said.contains("flexhil run` refuses the domain"), "{said}");
        assert_eq!(flexhil_rt::Outcome::exit_code(&c), 1);
        // the same name, ours: the longer domain's, neither refused nor named
        std::os::unix::fs::chown(&planted, Some(0), Some(0)).unwrap();
        check_owner(&d).unwrap();
        assert!(clean(&d).unwrap().kept.is_empty());
        assert!(
            planted.exists(),
            "a longer domain's file is not this one's to remove"
        );
        std::fs::remove_file(&planted).unwrap();
    }

    #[test]
    fn a_root_folder_of_another_user_is_refused_naming_its_owner() {
        // SAFETY: geteuid has no preconditions.
        if unsafe { libc::geteuid() } != 0 {
            eprintln!("SKIPPED: needs root to make a folder owned by another user");
            return;
        }
        let root = std::env::temp_dir().join(format!("flexhil-root-{}", std::process::id()));
        std::fs::create_dir_all(root.join("services")).unwrap();
        check_root(&root).unwrap();
        std::os::unix::fs::chown(root.join("services"), Some(65534), Some(65534)).unwrap();
        let e = check_root(&root).unwrap_err().to_string();
        assert!(e.contains("services belongs to uid 65534"), "{e}");
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn domains_are_checked() {
        assert_eq!(domain_prefix("run42").unwrap(), "flexhil_run42_");
        assert!(domain_prefix("").is_err());
        assert!(domain_prefix("a/b").is_err());
        assert!(domain_config("t-1_x").is_ok());
    }
}
