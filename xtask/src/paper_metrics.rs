//! The study's metrics that the paper's figures and claims use (registration-sim names).
#![allow(non_upper_case_globals)]

pub const GrossRangeAam1: &str = "aam_gross_range_1_m";
pub const GrossRangeAam2: &str = "aam_gross_range_2_m";
pub const GrossRangeObem1: &str = "obem_gross_range_1_m";
pub const GrossRangeObem2: &str = "obem_gross_range_2_m";
pub const ElevationAam1: &str = "aam_elevation_1_deg";
pub const ElevationAam2: &str = "aam_elevation_2_deg";
pub const ElevationObem1: &str = "obem_elevation_1_deg";
pub const ElevationObem2: &str = "obem_elevation_2_deg";
pub const AzYawAam1: &str = "aam_azimuth_minus_yaw_1_deg";
pub const AzYawAam2: &str = "aam_azimuth_minus_yaw_2_deg";
pub const AzYawObem1: &str = "obem_azimuth_minus_yaw_1_deg";
pub const AzYawObem2: &str = "obem_azimuth_minus_yaw_2_deg";
pub const PitchAam1: &str = "aam_pitch_1_deg";
pub const PitchAam2: &str = "aam_pitch_2_deg";
pub const RollAam1: &str = "aam_roll_1_deg";
pub const RollAam2: &str = "aam_roll_2_deg";
pub const RawX: &str = "raw_1_east_m";
pub const RawY: &str = "raw_1_north_m";
pub const RawZ: &str = "raw_1_up_m";
pub const ObemX: &str = "obem_rectified_1_east_m";
pub const ObemY: &str = "obem_rectified_1_north_m";
pub const ObemZ: &str = "obem_rectified_1_up_m";
pub const AamX: &str = "aam_rectified_1_east_m";
pub const AamY: &str = "aam_rectified_1_north_m";
pub const AamZ: &str = "aam_rectified_1_up_m";
pub const AamNoPrX: &str = "aam_without_pitch_roll_rectified_1_east_m";
pub const AamNoPrY: &str = "aam_without_pitch_roll_rectified_1_north_m";
pub const AamNoPrZ: &str = "aam_without_pitch_roll_rectified_1_up_m";
pub const NeesAam: &str = "aam_nees";
pub const NeesObem: &str = "obem_nees";
/// Every one of them.
pub const ALL: [&str; 30] = [
    GrossRangeAam1,
    GrossRangeAam2,
    GrossRangeObem1,
    GrossRangeObem2,
    ElevationAam1,
    ElevationAam2,
    ElevationObem1,
    ElevationObem2,
    AzYawAam1,
    AzYawAam2,
    AzYawObem1,
    AzYawObem2,
    PitchAam1,
    PitchAam2,
    RollAam1,
    RollAam2,
    RawX,
    RawY,
    RawZ,
    ObemX,
    ObemY,
    ObemZ,
    AamX,
    AamY,
    AamZ,
    AamNoPrX,
    AamNoPrY,
    AamNoPrZ,
    NeesAam,
    NeesObem,
];
