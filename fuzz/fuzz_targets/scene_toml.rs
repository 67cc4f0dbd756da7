//! A scene.toml of arbitrary bytes, beside a valid OBJ and MTL: loading it and building the
//! world return a scene or an error, never panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

const OBJ: &str = "mtllib scene.mtl\nv -1 0 -1\nv 1 0 -1\nv 1 0 1\nv 0 1 0\n\
                   usemtl white\nf 1 2 3\nusemtl light\nf 1 3 4\n";
const MTL: &str = "newmtl white\nKd 0.8 0.8 0.8\nnewmtl light\nKd 0 0 0\nKe 5 5 5\n";

fuzz_target!(|data: &[u8]| {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(dir.path().join("scene.toml"), data).expect("write");
    std::fs::write(dir.path().join("scene.obj"), OBJ).expect("write");
    std::fs::write(dir.path().join("scene.mtl"), MTL).expect("write");
    let _ = wavepath::prepare::prepare(&dir.path().join("scene.toml"), &Default::default(), |_| {});
});
