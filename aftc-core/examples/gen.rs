fn main() {
    let spec = aftc_core::spec::Spec::default_spec().unwrap();
    print!("{}", aftc_core::codegen::generate_pretty(&spec).unwrap());
}
