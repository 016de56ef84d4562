use modia_runtime::model;

model! {
    pub model AddsVoltsToAmperes {
        param R(unit = "Ohm") = 10.0;
        var v(unit = "V"), i(unit = "A", init = 1.0);
        equations { v = R * i; der(i) = -(v + i); }
    }
}

model! {
    pub model WrongExponent {
        param R(unit = "Ohm") = 10.0;
        var v(unit = "V"), i(unit = "A");
        equations { v = R * i^3; i = 1.0; }
    }
}

model! {
    pub model BadUnitString {
        param c(unit = "J/kg.K") = 4.2;
        var T(init = 1.0);
        equations { der(T) = -c * T; }
    }
}

model! {
    pub connector Pin { potential v(unit = "V"); flow i(unit = "A"); }
    pub connector Port { potential v(unit = "A"); flow i(unit = "A"); }
    pub model Source { p: Pin; equations { p.v = 1.0; } }
    pub model Sink { p: Port; equations { p.v = 1.0; } }
    pub model MismatchedPorts {
        a: Source;
        b: Sink;
        connect(a.p, b.p);
    }
}

model! {
    pub model KilometresAndMetres {
        var x(unit = "km", init = 0.0), v(unit = "m/s");
        equations { v = 1.0; der(x) = v; }
    }
}

fn main() {}
