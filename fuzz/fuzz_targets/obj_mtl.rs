//! An OBJ and its MTL of arbitrary bytes (split at the first NUL byte): loading the mesh
//! and building the world return a scene or an error, never panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let (obj, mtl) = match data.iter().position(|&b| b == 0) {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (data, &[][..]),
    };
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(dir.path().join("scene.obj"), obj).expect("write");
    std::fs::write(dir.path().join("scene.mtl"), mtl).expect("write");
    let _ = wavepath::prepare::prepare(&dir.path().join("scene.obj"), &Default::default(), |_| {});
});
