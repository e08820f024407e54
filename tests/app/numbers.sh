# Numeric checks for the shell tests (sourced). awk compares an empty or non-numeric value as a
# string, so `awk -v x="" 'BEGIN { exit !(x < 1) }'` succeeds: a metric that is missing from a
# file would pass a bound. These check that the value is a number first.

# is_number VALUE: a decimal number (sign, digits, optional fraction and exponent); not empty,
# not "nan" or "inf".
is_number() {
  [[ $1 =~ ^[-+]?([0-9]+(\.[0-9]*)?|\.[0-9]+)([eE][-+]?[0-9]+)?$ ]]
}

# number_satisfies VALUE CONDITION: VALUE is a number and the awk CONDITION holds with it as x,
# e.g. number_satisfies "$ate" 'x <= 1.0'.
number_satisfies() {
  is_number "$1" && awk -v x="$1" "BEGIN { exit !($2) }"
}
