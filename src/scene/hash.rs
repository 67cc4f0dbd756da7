//! The scene's identity for checkpoints and shards: a hash of the bytes of every file it was
//! read from.
//!
//! Bytes, not paths: a scene copied to another machine (a cluster node's scratch disk, a
//! container's volume) has the same hash, and a scene whose OBJ changed under the same name
//! has another.

use anyhow::{Context, Result, anyhow, bail};
use sha2::{Digest, Sha256};
use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Sender, channel};
use std::thread::JoinHandle;

/// SHA-256, in hex, over each source file's length (8 bytes, little-endian) and bytes, in
/// reading order.
pub fn scene_hash(sources: &[PathBuf]) -> Result<String> {
    let mut hasher = Sha256::new();
    for path in sources {
        add_file(&mut hasher, path)?;
    }
    Ok(hex(&hasher.finalize()))
}

/// Feeds one source file to the hash: its length, then its bytes, streamed (a million
/// triangles are a 41 MB OBJ, which the loader holds already).
fn add_file(hasher: &mut Sha256, path: &Path) -> Result<()> {
    let cannot_read = || format!("cannot read {}", path.display());
    let mut file = File::open(path).with_context(cannot_read)?;
    let length = file.metadata().with_context(cannot_read)?.len();
    hasher.update(length.to_le_bytes());
    let hashed = std::io::copy(&mut (&mut file).take(length), hasher).with_context(cannot_read)?;
    // The length must be the bytes' own: a file that shrank or grew meanwhile is refused.
    if hashed != length || file.read(&mut [0u8]).with_context(cannot_read)? != 0 {
        bail!("{} changed while it was read", path.display());
    }
    Ok(())
}

/// The files a scene is read from, in reading order, and their [`scene_hash`]: with
/// [`Hashing::WhileLoading`], computed on a thread of its own from the moment each file is
/// named. Hashing the million-triangle OBJ takes 0.3 s on one core, parsing it about four
/// times as long on the other, so the hash is ready before the BVH build needs both cores,
/// where computing it after loading added the 0.3 s to every render's start.
#[derive(Debug, Default)]
pub struct Sources {
    paths: Vec<PathBuf>,
    /// The hashing thread, or `None` when none was asked for or could be started, or the
    /// hash was taken:
    /// [`Sources::hash`] then hashes the files itself.
    hasher: Option<Hasher>,
}

/// When a scene's files are hashed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Hashing {
    /// Only when [`Sources::hash`] is called, all at once: for commands that never write
    /// the hash, which would otherwise spend the core the parse leaves idle re-reading files.
    #[default]
    OnRequest,
    /// On a thread of its own while the scene loads: for commands that write the hash.
    WhileLoading,
}

/// A thread hashing the paths it is sent, in the order it gets them.
#[derive(Debug)]
struct Hasher {
    paths: Sender<PathBuf>,
    digest: JoinHandle<Result<String>>,
}

impl Sources {
    /// No sources yet, to be hashed as `hashing` says.
    pub fn new(hashing: Hashing) -> Self {
        match hashing {
            Hashing::OnRequest => Self::default(),
            Hashing::WhileLoading => Self::hashed_while_loading(),
        }
    }

    /// No sources yet, and a thread waiting to hash them.
    fn hashed_while_loading() -> Self {
        let (paths, named) = channel::<PathBuf>();
        let thread = std::thread::Builder::new()
            .name("scene-hash".into())
            .spawn(move || {
                let mut hasher = Sha256::new();
                for path in named {
                    add_file(&mut hasher, &path)?;
                }
                Ok(hex(&hasher.finalize()))
            });
        Self {
            paths: Vec::new(),
            // Without a thread the hash is still right, only computed at the end.
            hasher: thread.ok().map(|digest| Hasher { paths, digest }),
        }
    }

    /// Records the next file the scene is read from, and starts hashing it.
    pub fn push(&mut self, path: PathBuf) {
        if let Some(hasher) = &self.hasher {
            // A send fails only once the thread has stopped at a file it could not read,
            // and `hash` reports that error.
            let _ = hasher.paths.send(path.clone());
        }
        self.paths.push(path);
    }

    /// Every file recorded, in reading order.
    pub fn paths(&self) -> &[PathBuf] {
        &self.paths
    }

    /// The [`scene_hash`] of the files recorded, waiting for the thread to finish them.
    pub fn hash(&mut self) -> Result<String> {
        match self.hasher.take() {
            Some(Hasher { paths, digest }) => {
                // Closing the channel tells the thread that no file follows.
                drop(paths);
                digest
                    .join()
                    .map_err(|_| anyhow!("the thread hashing the scene's files panicked"))?
            }
            None => scene_hash(&self.paths),
        }
    }
}

/// Bytes as lower-case hex digits.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn files(dir: &Path, contents: &[&str]) -> Vec<PathBuf> {
        contents
            .iter()
            .enumerate()
            .map(|(i, text)| {
                let path = dir.join(format!("source{i}.txt"));
                std::fs::write(&path, text).expect("write");
                path
            })
            .collect()
    }

    #[test]
    fn hashing_while_loading_or_on_request_gives_the_scene_hash_of_the_same_files() {
        let dir = tempfile::tempdir().expect("temp dir");
        let paths = files(
            dir.path(),
            &["v 0 0 0\n", "newmtl white\n", "", "f 1 2 3\n"],
        );
        let mut sources = Sources::new(Hashing::WhileLoading);
        assert!(sources.hasher.is_some(), "the hashing thread starts");
        paths.iter().for_each(|p| sources.push(p.clone()));
        assert_eq!(sources.paths(), &paths[..]);
        let expected = scene_hash(&paths).expect("hashes");
        assert_eq!(sources.hash().expect("hashes"), expected);
        // Asked again, the files are hashed again, to the same answer.
        assert_eq!(sources.hash().expect("hashes"), expected);
        let mut on_request = Sources::new(Hashing::OnRequest);
        assert!(
            on_request.hasher.is_none(),
            "no thread until the hash is asked for"
        );
        paths.iter().for_each(|p| on_request.push(p.clone()));
        assert_eq!(on_request.hash().expect("hashes"), expected);
        assert_eq!(Hashing::default(), Hashing::OnRequest, "hashing is opt-in");
    }

    #[test]
    fn the_hash_depends_on_the_order_and_the_boundaries_of_the_files() {
        let dir = tempfile::tempdir().expect("temp dir");
        let subdir = |name: &str| {
            let path = dir.path().join(name);
            std::fs::create_dir(&path).expect("mkdir");
            path
        };
        let ab_c = files(&subdir("ab_c"), &["ab", "c"]);
        let a_bc = files(&subdir("a_bc"), &["a", "bc"]);
        let c_ab: Vec<PathBuf> = ab_c.iter().rev().cloned().collect();
        let hash = |paths: &[PathBuf]| scene_hash(paths).expect("hashes");
        assert_ne!(hash(&ab_c), hash(&a_bc), "the same bytes, split otherwise");
        assert_ne!(hash(&ab_c), hash(&c_ab), "the same files, in another order");
        let copy = files(&subdir("copy"), &["ab", "c"]);
        assert_eq!(hash(&ab_c), hash(&copy), "bytes, not paths");
    }

    #[test]
    fn a_file_that_cannot_be_read_is_reported_when_the_hash_is_asked_for() {
        let dir = tempfile::tempdir().expect("temp dir");
        let mut sources = Sources::hashed_while_loading();
        let missing = dir.path().join("missing.obj");
        sources.push(missing.clone());
        sources.push(files(dir.path(), &["after it"]).remove(0));
        let error = format!("{:#}", sources.hash().expect_err("unreadable"));
        assert!(error.contains(&missing.display().to_string()), "{error}");
    }
}
