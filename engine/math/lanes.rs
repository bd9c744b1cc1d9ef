//! Structure-of-arrays layout: a value of type `T` for `W` runs at once, as
//! `T::Soa<W>`, where every `f64` of `T` becomes an `[f64; W]` (one vector
//! load per field) and every array `[T; N]` becomes `[T::Soa<W>; N]` (so a
//! matrix of coefficients stays lane-minor, `a[r][c][lane]`, never a gather).
//!
//! Each model struct the lane kernel reads implements [`Lanes`] beside its
//! own definition, with [`lanes!`](crate::lanes): the field list is written
//! once there, and a field added to the struct but not to the list fails to
//! compile (`get` builds the struct literal).

/// A type with a structure-of-arrays form for `W` lanes.
pub trait Lanes: Copy {
    /// `W` values of `Self`, field by field.
    type Soa<const W: usize>: Copy;
    /// Every lane zero (`false`, the first variant).
    fn zeroed<const W: usize>() -> Self::Soa<W>;
    /// Lane `l` of `soa` (an inlined gather of one value per field).
    fn get<const W: usize>(soa: &Self::Soa<W>, l: usize) -> Self;
    /// Set lane `l` of `soa` to `v`.
    fn set<const W: usize>(soa: &mut Self::Soa<W>, l: usize, v: &Self);
    /// Set lane `l` to `v` where `mask` is all ones, keep it where it is zero,
    /// with bit operations ([`Blend`]): no select, so no masked store.
    fn merge<const W: usize>(soa: &mut Self::Soa<W>, l: usize, v: &Self, mask: u64);
}

/// A value chosen bitwise by a mask: `a` where `mask` is all ones, `b` where
/// it is zero. AVX2 has no cheap masked store on AMD's cores (`vmaskmovpd` is
/// microcoded there), and LLVM turns `x = if m { a } else { x }` into one;
/// with the mask an opaque `u64` from memory the merge stays three bit
/// operations and a plain store.
pub trait Blend: Copy {
    /// `a` where `mask` is all ones, `b` where it is zero.
    fn blend(a: Self, b: Self, mask: u64) -> Self;
}

impl Blend for f64 {
    #[inline(always)]
    fn blend(a: f64, b: f64, mask: u64) -> f64 {
        f64::from_bits((a.to_bits() & mask) | (b.to_bits() & !mask))
    }
}

impl Blend for i64 {
    #[inline(always)]
    fn blend(a: i64, b: i64, mask: u64) -> i64 {
        (a & mask as i64) | (b & !mask as i64)
    }
}

impl Blend for u64 {
    #[inline(always)]
    fn blend(a: u64, b: u64, mask: u64) -> u64 {
        (a & mask) | (b & !mask)
    }
}

impl Blend for bool {
    #[inline(always)]
    fn blend(a: bool, b: bool, mask: u64) -> bool {
        (a & (mask != 0)) | (b & (mask == 0))
    }
}

crate::lanes!(scalar f64);
crate::lanes!(scalar i64);
crate::lanes!(scalar u64);
crate::lanes!(scalar bool);

impl<T: Lanes, const N: usize> Lanes for [T; N] {
    type Soa<const W: usize> = [T::Soa<W>; N];
    #[inline(always)]
    fn zeroed<const W: usize>() -> Self::Soa<W> {
        std::array::from_fn(|_| T::zeroed())
    }
    #[inline(always)]
    fn get<const W: usize>(soa: &Self::Soa<W>, l: usize) -> Self {
        std::array::from_fn(|i| T::get(&soa[i], l))
    }
    #[inline(always)]
    fn set<const W: usize>(soa: &mut Self::Soa<W>, l: usize, v: &Self) {
        for i in 0..N {
            T::set(&mut soa[i], l, &v[i]);
        }
    }
    #[inline(always)]
    fn merge<const W: usize>(soa: &mut Self::Soa<W>, l: usize, v: &Self, mask: u64) {
        for i in 0..N {
            T::merge(&mut soa[i], l, &v[i], mask);
        }
    }
}

/// Implements [`Lanes`](crate::math::lanes::Lanes) for the struct `$t` with
/// the fields listed (each with its type), generating its SoA form `$soa<W>`
/// on a cache line (`repr(align(64))`), with the same field names:
///
/// ```ignore
/// lanes!(ContactModel => ContactModelLanes { h_contact: f64, k: f64, c: f64 });
/// ```
///
/// For a field-less enum, `lanes!(enum $t)` stores it per lane as itself;
/// `lanes!(scalar $t)` does so for a type with [`Blend`] and a default.
#[macro_export]
macro_rules! lanes {
    (scalar $t:ty) => {
        impl $crate::math::lanes::Lanes for $t {
            type Soa<const W: usize> = [$t; W];
            #[inline(always)]
            fn zeroed<const W: usize>() -> [$t; W] {
                [<$t>::default(); W]
            }
            #[inline(always)]
            fn get<const W: usize>(soa: &[$t; W], l: usize) -> $t {
                soa[l]
            }
            #[inline(always)]
            fn set<const W: usize>(soa: &mut [$t; W], l: usize, v: &$t) {
                soa[l] = *v;
            }
            #[inline(always)]
            fn merge<const W: usize>(soa: &mut [$t; W], l: usize, v: &$t, mask: u64) {
                soa[l] = $crate::math::lanes::Blend::blend(*v, soa[l], mask);
            }
        }
    };
    (enum $t:ty) => {
        impl $crate::math::lanes::Blend for $t {
            #[inline(always)]
            fn blend(a: $t, b: $t, mask: u64) -> $t {
                if mask != 0 { a } else { b }
            }
        }
        $crate::lanes!(scalar $t);
    };
    ($t:ident => $soa:ident { $($f:ident : $ft:ty),* $(,)? }) => {
        #[doc = concat!("[`", stringify!($t), "`] for `W` lanes, field by field ([`Lanes`](crate::math::lanes::Lanes)).")]
        #[derive(Clone, Copy)]
        #[repr(align(64))]
        #[allow(missing_docs)]
        pub struct $soa<const W: usize> {
            $(pub $f: <$ft as $crate::math::lanes::Lanes>::Soa<W>,)*
        }

        impl $crate::math::lanes::Lanes for $t {
            type Soa<const W: usize> = $soa<W>;
            #[inline(always)]
            fn zeroed<const W: usize>() -> $soa<W> {
                $soa { $($f: <$ft as $crate::math::lanes::Lanes>::zeroed(),)* }
            }
            #[inline(always)]
            fn get<const W: usize>(soa: &$soa<W>, l: usize) -> $t {
                $t { $($f: <$ft as $crate::math::lanes::Lanes>::get(&soa.$f, l),)* }
            }
            #[inline(always)]
            fn set<const W: usize>(soa: &mut $soa<W>, l: usize, v: &$t) {
                $(<$ft as $crate::math::lanes::Lanes>::set(&mut soa.$f, l, &v.$f);)*
            }
            #[inline(always)]
            fn merge<const W: usize>(soa: &mut $soa<W>, l: usize, v: &$t, mask: u64) {
                $(<$ft as $crate::math::lanes::Lanes>::merge(&mut soa.$f, l, &v.$f, mask);)*
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct Inner {
        pub a: f64,
        pub rows: [[f64; 2]; 3],
    }
    crate::lanes!(Inner => InnerLanes { a: f64, rows: [[f64; 2]; 3] });

    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct Outer {
        pub n: i64,
        pub on: bool,
        pub inner: Inner,
    }
    crate::lanes!(Outer => OuterLanes { n: i64, on: bool, inner: Inner });

    #[test]
    fn a_lane_round_trips_and_arrays_stay_lane_minor() {
        let v = Outer { n: 7, on: true, inner: Inner { a: 1.5, rows: [[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]] } };
        let mut soa = Outer::zeroed::<4>();
        Outer::set(&mut soa, 2, &v);
        assert_eq!(Outer::get(&soa, 2), v);
        assert_eq!(Outer::get(&soa, 1).n, 0);
        // `rows[r][c]` is one contiguous row of lanes.
        assert_eq!(soa.inner.rows[2][1], [0.0, 0.0, 6.0, 0.0]);
        assert_eq!(std::mem::align_of::<OuterLanes<4>>(), 64);
        let w = Outer { n: 9, on: false, inner: Inner { a: -1.0, rows: [[0.0; 2]; 3] } };
        Outer::merge(&mut soa, 2, &w, 0);
        assert_eq!(Outer::get(&soa, 2), v);
        Outer::merge(&mut soa, 2, &w, u64::MAX);
        assert_eq!(Outer::get(&soa, 2), w);
    }
}
