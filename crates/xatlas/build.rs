fn main() {
    println!("cargo:rerun-if-changed=src/shim.cpp");
    println!("cargo:rerun-if-changed=vendor/xatlas.cpp");
    println!("cargo:rerun-if-changed=vendor/xatlas.h");
    cc::Build::new()
        .cpp(true)
        .std("c++11")
        .define("NDEBUG", None)
        .opt_level(2)
        .warnings(false)
        .file("src/shim.cpp")
        .compile("lumatlas_xatlas");
}
