#pragma once

// Constants of unit conversions shared by the modules (one definition each, so that no two
// translation units carry their own copy).
namespace rgbds {

constexpr double kPi = 3.14159265358979323846;
constexpr double kRadiansPerDegree = kPi / 180.0;
constexpr double kMillimetresPerMetre = 1000.0;  // depth PNGs in millimetres
constexpr double kCentimetresPerMetre = 100.0;   // trajectory and depth errors reported in cm

}  // namespace rgbds
