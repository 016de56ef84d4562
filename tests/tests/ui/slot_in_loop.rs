use modia_runtime::model;

model! {
    model DiodeSlot {
        param A = 5, R = 100, C = 0.001, Is = 1e-12, Vt = 0.025;
        var vS, vR, vD(start = 0.6), i, vC(init = 0);
        equations {
            vS = A * sin(time);
            vS = vR + vD + vC;
            vR = R * i;
            #[replace_with_ann(diode)]
            i = Is * (exp(vD / Vt) - 1);
            C * der(vC) = i;
        }
    }
}

fn main() {}
