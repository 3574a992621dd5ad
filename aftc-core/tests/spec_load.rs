//! Loading the embedded paper spec.

use aftc_core::spec::Spec;

#[test]
fn default_spec_loads() {
    let s = Spec::default_spec().unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.name, "li2023");
    assert_eq!(s.followers, vec![1, 2, 3, 4]);
    assert_eq!(s.leaders, vec![0, 0, 1, 2]);
    let names: Vec<&str> = s
        .controller
        .states
        .iter()
        .map(|x| x.def.name.as_str())
        .collect();
    println!("{names:?}");
    for d in &s.controller.signals {
        println!("{} = {}", d.name, s.graph.print(d.expr));
    }
    let t = s.param_table(None, &[]).unwrap();
    println!("{:?}", t.values[0]);
}
