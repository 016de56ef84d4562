//! Expressions → Rust tokens, keeping constants in `f64` where the scalar
//! type is not needed.

use super::names::Locals;
use crate::symbolic::{BinOp, CmpOp, Cond, Expr, Func, IfSpine};
use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::quote;

/// Emits expressions for one scalar type (`T` in the generic functions,
/// `f64` for parameter defaults).
pub struct Emitter<'a> {
    /// Locals of the model's names.
    pub locals: &'a Locals,
    /// Locals of [`Expr::Shared`] sub-expressions, by number.
    pub shared: &'a [Ident],
    /// The scalar type's tokens.
    pub ty: TokenStream,
}

/// Emitted code and whether it is a plain `f64` constant expression.
struct Code {
    tokens: TokenStream,
    constant: bool,
}

impl Emitter<'_> {
    /// The tokens of `e` as a value of the scalar type.
    pub fn scalar(&self, e: &Expr) -> TokenStream {
        let code = self.emit(e);
        self.lift(code)
    }

    fn lift(&self, code: Code) -> TokenStream {
        let ty = &self.ty;
        let tokens = code.tokens;
        // `f64` constants need no conversion when the scalar is `f64` itself.
        let is_f64 = ty.to_string() == "f64";
        if code.constant && !is_f64 {
            quote!(<#ty>::from(#tokens))
        } else {
            tokens
        }
    }

    fn emit(&self, e: &Expr) -> Code {
        crate::stack::deep(|| self.emit_one(e))
    }

    fn emit_one(&self, e: &Expr) -> Code {
        let scalar = |tokens| Code {
            tokens,
            constant: false,
        };
        match e {
            Expr::Const(c) => Code {
                tokens: number(*c),
                constant: true,
            },
            Expr::Time => scalar(quote!(time)),
            Expr::Param(i) => scalar(ident(&self.locals.params[*i])),
            Expr::Var(i) => scalar(ident(&self.locals.vars[*i])),
            Expr::Der(i) => scalar(ident(&self.locals.ders[*i])),
            Expr::Shared(k) => scalar(ident(&self.shared[*k])),
            Expr::Neg(a) => {
                let a = self.emit(a);
                let t = wrap(&a.tokens);
                Code {
                    tokens: quote!(-#t),
                    constant: a.constant,
                }
            }
            Expr::Bin(op, a, b) => self.binary(*op, self.emit(a), self.emit(b)),
            Expr::Call(f, args) => self.builtin(*f, args),
            Expr::Powi(a, n) => {
                let a = self.scalar(a);
                scalar(quote!(::modia_runtime::__private::powi(#a, #n)))
            }
            // Through `math::user_fn` (for one to eight arguments, as it
            // takes them), so that a function that is not generic over the
            // scalar is an error at the call in the equation.
            Expr::User(path, args) if (1..=8).contains(&args.len()) => {
                let args = args.iter().map(|a| self.scalar(a));
                let ty = &self.ty;
                // rustc reports the unmet bound at the inferred function type.
                let f = syn::Token![_](syn::spanned::Spanned::span(path));
                scalar(
                    quote!(::modia_runtime::__private::user_fn::<#ty, _, #f>(#path, (#(#args,)*))),
                )
            }
            Expr::User(path, args) => {
                let args = args.iter().map(|a| self.scalar(a));
                scalar(quote!(#path(#(#args),*)))
            }
            Expr::If(c, a, b) => {
                if let Some(spine) = crate::symbolic::if_spine(e) {
                    return scalar(self.spine(&spine));
                }
                let (c, a, b) = (self.cond(c), self.emit(a), self.emit(b));
                if a.constant && b.constant {
                    let (a, b) = (a.tokens, b.tokens);
                    Code {
                        tokens: quote!(if #c { #a } else { #b }),
                        constant: true,
                    }
                } else {
                    let (a, b) = (self.lift(a), self.lift(b));
                    scalar(quote!(if #c { #a } else { #b }))
                }
            }
        }
    }

    /// A nest of `if`s as one labelled block of early exits (see
    /// [`crate::symbolic::IfSpine`]); nested spines get labels of their own.
    fn spine(&self, spine: &IfSpine) -> TokenStream {
        let depth = SPINE_DEPTH.get();
        SPINE_DEPTH.set(depth + 1);
        let label = syn::Lifetime::new(&format!("'modia_if{depth}"), Span::call_site());
        let exits = spine.exits.iter().map(|exit| {
            let c = self.cond(exit.cond);
            let c = if exit.taken_when { c } else { quote!(!(#c)) };
            let value = self.scalar(exit.value);
            quote!(if #c { break #label #value; })
        });
        let exits: Vec<TokenStream> = exits.collect();
        let last = self.scalar(spine.last);
        SPINE_DEPTH.set(depth);
        quote!(#label: { #(#exits)* #last })
    }

    fn binary(&self, op: BinOp, a: Code, b: Code) -> Code {
        let ty = &self.ty;
        let sym = match op {
            BinOp::Add => quote!(+),
            BinOp::Sub => quote!(-),
            BinOp::Mul => quote!(*),
            BinOp::Div => quote!(/),
        };
        let (ta, tb) = (wrap(&a.tokens), wrap(&b.tokens));
        let tokens = match (a.constant, b.constant, op) {
            // A constant on the left of a commuting operator moves to the right
            // (`f64 op T` is not implemented for a generic scalar); exact in IEEE.
            (true, false, BinOp::Add | BinOp::Mul) => quote!(#tb #sym #ta),
            (true, false, _) => quote!(<#ty>::from(#ta) #sym #tb),
            _ => quote!(#ta #sym #tb),
        };
        Code {
            tokens,
            constant: a.constant && b.constant,
        }
    }

    fn builtin(&self, f: Func, args: &[Expr]) -> Code {
        if f == Func::Pow {
            let base = self.scalar(&args[0]);
            let exponent = self.emit(&args[1]);
            let tokens = if exponent.constant {
                let n = exponent.tokens;
                quote!(::modia_runtime::__private::powf(#base, #n))
            } else {
                let n = exponent.tokens;
                quote!(::modia_runtime::__private::pow(#base, #n))
            };
            return Code {
                tokens,
                constant: false,
            };
        }
        let name = Ident::new(f.name(), Span::call_site());
        let args = args.iter().map(|a| self.scalar(a));
        Code {
            tokens: quote!(::modia_runtime::__private::#name(#(#args),*)),
            constant: false,
        }
    }

    /// The tokens of condition `c` (a `bool`).
    pub fn cond(&self, c: &Cond) -> TokenStream {
        crate::stack::deep(|| self.cond_one(c))
    }

    fn cond_one(&self, c: &Cond) -> TokenStream {
        match c {
            Cond::Cmp(op, a, b) => {
                let side = |e: &Expr| {
                    let code = self.emit(e);
                    let t = code.tokens;
                    if code.constant {
                        wrap(&t)
                    } else {
                        quote!(::modia_runtime::__private::value(#t))
                    }
                };
                let (a, b) = (side(a), side(b));
                let op = match op {
                    CmpOp::Lt => quote!(<),
                    CmpOp::Le => quote!(<=),
                    CmpOp::Gt => quote!(>),
                    CmpOp::Ge => quote!(>=),
                    CmpOp::Eq => quote!(==),
                    CmpOp::Ne => quote!(!=),
                };
                quote!(#a #op #b)
            }
            Cond::And(a, b) => {
                let (a, b) = (self.cond(a), self.cond(b));
                quote!((#a && #b))
            }
            Cond::Or(a, b) => {
                let (a, b) = (self.cond(a), self.cond(b));
                quote!((#a || #b))
            }
            Cond::Not(a) => {
                let a = self.cond(a);
                quote!(!(#a))
            }
        }
    }
}

thread_local! {
    /// How many [`IfSpine`] blocks enclose the code being emitted.
    static SPINE_DEPTH: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

fn ident(i: &Ident) -> TokenStream {
    quote!(#i)
}

/// Parenthesizes compound code so that operator precedence is explicit;
/// prettyplease drops nothing, and rustc folds the parentheses away.
fn wrap(tokens: &TokenStream) -> TokenStream {
    let mut iter = tokens.clone().into_iter();
    match (iter.next(), iter.next()) {
        (Some(_), None) => tokens.clone(),
        _ => quote!((#tokens)),
    }
}

/// An `f64` literal; negative values and non-finite values as expressions
/// (`quote!` of an infinite `f64` would panic).
pub fn number(c: f64) -> TokenStream {
    if c.is_nan() {
        quote!(f64::NAN)
    } else if c.is_infinite() {
        if c > 0.0 {
            quote!(f64::INFINITY)
        } else {
            quote!(f64::NEG_INFINITY)
        }
    } else if c < 0.0 || (c == 0.0 && c.is_sign_negative()) {
        let lit = Literal::f64_unsuffixed(-c);
        quote!((-#lit))
    } else {
        let lit = Literal::f64_unsuffixed(c);
        quote!(#lit)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::syntax::ModelBlock;

    fn emit_rhs(src: &str, ty: TokenStream) -> String {
        let block: ModelBlock = syn::parse_str(src).unwrap();
        let flat = crate::flatten::flatten(&block.models[0]).unwrap();
        let locals = Locals::new(&flat);
        Emitter {
            locals: &locals,
            shared: &[],
            ty,
        }
        .scalar(&flat.equations[0].rhs)
        .to_string()
    }

    #[test]
    fn constants_move_right_or_are_lifted() {
        let s = emit_rhs(
            "model M { param k = 1; var x; equations { der(x) = 2 * x + 1 - 3 / k; } }",
            quote!(T),
        );
        assert_eq!(s, "((x * 2.0) + 1.0) - (< T > :: from (3.0) / k)");
    }

    #[test]
    fn builtins_and_conditions_go_through_the_runtime() {
        let s = emit_rhs(
            "model M { var x; equations { der(x) = if time < 1 { sin(x) } else { -2 }; } }",
            quote!(T),
        );
        assert_eq!(
            s,
            "if :: modia_runtime :: __private :: value (time) < 1.0 { :: modia_runtime :: __private :: sin (x) } else { < T > :: from ((- 2.0)) }"
        );
        let s = emit_rhs(
            "model M { var x; equations { der(x) = pow(x, 2.5) + pow(2, x); } }",
            quote!(T),
        );
        assert!(s.contains("__private :: powf (x , 2.5)"), "{s}");
        assert!(
            s.contains("__private :: pow (< T > :: from (2.0) , x)"),
            "{s}"
        );
    }

    /// A nest of ifs is one block of exits, each taken on its condition or
    /// its negation, every value lifted to the scalar type.
    #[test]
    fn a_deep_if_nest_is_emitted_flat() {
        let n = crate::symbolic::IF_SPINE;
        let nest = format!(
            "{}x{}",
            "if time < 1 { 2 } else { ".repeat(n),
            " }".repeat(n)
        );
        let src = format!("model M {{ var x; equations {{ der(x) = {nest}; }} }}");
        let s = emit_rhs(&src, quote!(T));
        let exit = "if :: modia_runtime :: __private :: value (time) < 1.0 { break 'modia_if0 < T > :: from (2.0) ; }";
        assert_eq!(s, format!("'modia_if0 : {{ {} x }}", [exit; 16].join(" ")));
        let nested = format!(
            "model M {{ var x; equations {{ der(x) = if time > 3 {{ {nest} }} else {{ -x }}; }} }}"
        );
        let s = emit_rhs(&nested, quote!(f64));
        let first = "'modia_if0 : { if ! (:: modia_runtime :: __private :: value (time) > 3.0) { break 'modia_if0 - x ; }";
        assert!(s.starts_with(first), "{s}");
        assert_eq!(s.matches("break 'modia_if0 2.0 ;").count(), 16, "{s}");
    }

    #[test]
    fn constant_expressions_stay_f64() {
        let s = emit_rhs(
            "model M { var x; equations { der(x) = 2 * 3 + x; } }",
            quote!(T),
        );
        assert_eq!(s, "x + (2.0 * 3.0)");
    }
}
