"""Physical and geodetic constants, in SI units.

Each value names its source. Import the names, never retype the numbers.
"""

# --- Earth: WGS-84 (NIMA TR8350.2, 3rd ed., 2000, Table 3.1 and 3.4) -------------------
WGS84_A = 6378137.0
"""WGS-84 semi-major axis (equatorial radius), m."""
WGS84_F = 1.0 / 298.257223563
"""WGS-84 flattening, -."""
WGS84_B = WGS84_A * (1.0 - WGS84_F)
"""WGS-84 semi-minor axis (polar radius), m."""
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)
"""WGS-84 first eccentricity squared, -."""
WGS84_GM = 3.986004418e14
"""WGS-84 geocentric gravitational constant (with atmosphere), m^3/s^2."""
WGS84_OMEGA = 7.292115e-5
"""WGS-84 nominal mean angular velocity of the Earth, rad/s."""

# --- Earth gravity: EGM96 / WGS-84 (Lemoine et al., 1998, NASA/TP-1998-206861) -----------
EGM96_GM = 3.986004415e14
"""EGM96 geocentric gravitational constant, m^3/s^2."""
EGM96_R = 6378136.3
"""EGM96 reference radius, m."""
# Unnormalised zonal coefficients J_n = -C_n0 (EGM96 C_n0 de-normalised by sqrt(2n+1)).
J2 = 1.08262668355e-3
"""Second zonal harmonic (EGM96, unnormalised), -."""
J3 = -2.53265648533e-6
"""Third zonal harmonic (EGM96, unnormalised), -."""
J4 = -1.61962159137e-6
"""Fourth zonal harmonic (EGM96, unnormalised), -."""
J5 = -2.27296082869e-7
"""Fifth zonal harmonic (EGM96, unnormalised), -."""
J6 = 5.40681239107e-7
"""Sixth zonal harmonic (EGM96, unnormalised), -."""

# --- WGS-72 (used by SGP/SGP4: Hoots & Roehrich 1980; Vallado et al. 2006, AIAA 2006-6753)
WGS72_MU = 3.986008e14
"""WGS-72 geocentric gravitational constant, m^3/s^2."""
WGS72_RE = 6378135.0
"""WGS-72 equatorial radius, m."""
# The SGP model's own constants, as printed in Spacetrack Report #3 (Hoots & Roehrich 1980,
# §5 and §12): lengths in earth radii (er) of 6378.135 km, times in minutes.
STR3_KE = 0.0743669161
"""sqrt(GM) of Spacetrack Report #3 (WGS-72), er^(3/2)/min."""
STR3_K2 = 5.413080e-4
"""k2 = J2 aE^2 / 2 of Spacetrack Report #3 (WGS-72 J2 = 1.082616e-3, aE = 1 er), er^2."""
STR3_J3 = -0.253881e-5
"""Third zonal harmonic J3 of Spacetrack Report #3 (WGS-72), -."""

# --- Earth rotation -----------------------------------------------------------------------
EARTH_ROTATION_RATE = 7.292115146706979e-5
"""Earth rotation rate (IERS Conventions 2010, from dERA/dt = 2π·1.00273781191135448/86400 s),
rad/s of UT1."""
MU_EARTH = WGS84_GM
"""Default geocentric gravitational constant used by leosim (WGS-84), m^3/s^2."""
R_EARTH = WGS84_A
"""Default Earth equatorial radius used by leosim (WGS-84), m."""
R_EARTH_MEAN = 6371008.8
"""IUGG mean Earth radius R1 (Moritz, Geodetic Reference System 1980), m."""
IGRF_RADIUS = 6371200.0
"""Reference radius a of the IGRF spherical-harmonic expansion (Alken et al. 2021, EPS 73, 49), m."""
R_CORE = 3480000.0
"""Radius of the Earth's core-mantle boundary (PREM: Dziewonski & Anderson 1981, PEPI 25, 297), m."""
MU_0 = 1.25663706212e-6
"""Vacuum magnetic permeability (CODATA 2018), N/A^2."""

# --- Astronomical constants (IAU 2012 Resolution B2; IAU 2015 Resolution B3; DE430) -------
AU = 149597870700.0
"""Astronomical unit (IAU 2012 Resolution B2, exact), m."""
C_LIGHT = 299792458.0
"""Speed of light in vacuum (exact, SI), m/s."""
R_SUN = 6.957e8
"""Nominal solar radius (IAU 2015 Resolution B3), m."""
R_MOON = 1737400.0
"""Mean lunar radius (IAU WGCCRE 2009 report, Archinal et al. 2011), m."""
MU_SUN = 1.32712440041e20
"""Heliocentric gravitational constant (DE430/DE440, Folkner et al. 2014), m^3/s^2."""
MU_MOON = 4.9028000661e12
"""Selenocentric gravitational constant (DE430, Folkner et al. 2014), m^3/s^2."""
EARTH_MOON_MASS_RATIO = 81.30056907419062
"""Earth/Moon mass ratio EMRAT of DE421 (Folkner et al. 2008), -."""

# --- Sun: flux and radiation pressure at 1 AU ---------------------------------------------
SOLAR_FLUX_1AU = 1361.0
"""Total solar irradiance at 1 AU, solar-cycle mean (Kopp & Lean 2011, GRL 38, L01706;
IAU 2015 Resolution B3 nominal value 1361 W/m^2), W/m^2."""
SOLAR_PRESSURE_1AU = SOLAR_FLUX_1AU / C_LIGHT
"""Solar radiation pressure on a perfect absorber at 1 AU, Φ/c ≈ 4.54e-6 N/m^2."""

# --- Time ---------------------------------------------------------------------------------
SECONDS_PER_DAY = 86400.0
"""SI seconds in a day of 86400 s (not a solar day), s."""
JD_J2000 = 2451545.0
"""Julian date of the J2000.0 epoch (2000-01-01 12:00 TT)."""
TT_MINUS_TAI = 32.184
"""TT − TAI (IAU 1991 Resolution A4), s."""
JD_MIN = 2415020.5
"""Earliest Julian date leosim accepts: 1900-01-01 00:00."""
JD_MAX = 2488069.5
"""Latest Julian date leosim accepts: 2100-01-01 00:00."""
