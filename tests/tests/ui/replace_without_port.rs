// A replacing model must have every port of the component it replaces.
modia_runtime::model! {
    connector Pin { potential v; flow i; }
    model Load { p: Pin; param R = 1.0; equations { p.v = R * p.i; } }
    model Source { p: Pin; equations { p.v = 1.0; } }
    model Open { param R = 1.0; var v; equations { v = R; } }
    model Circuit { load: Load; source: Source; connect(load.p, source.p); }
    model Broken { extends Circuit(replace load: Open); }
}

fn main() {}
