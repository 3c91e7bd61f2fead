"""Validates package.xml with catkin_pkg (the parser colcon/bloom use).

Usage: check_package.py PACKAGE_XML
Prints "name/format/build_type/groups" and one "dep KIND NAME" line per dependency, then
"valid". Exits 2 with catkin_pkg's message if the manifest is invalid or warns.
"""
import sys

from catkin_pkg.package import InvalidPackage, parse_package


def main():
    warnings = []
    try:
        pkg = parse_package(sys.argv[1], warnings=warnings)
        pkg.validate(warnings=warnings)
    except InvalidPackage as e:
        print(f"FAIL: {e}", file=sys.stderr)
        sys.exit(2)
    if warnings:
        print("FAIL: catkin_pkg warnings: " + "; ".join(warnings), file=sys.stderr)
        sys.exit(2)
    print(f"name {pkg.name}")
    print(f"format {pkg.package_format}")
    print(f"build_type {pkg.get_build_type()}")
    for group in pkg.member_of_groups:
        print(f"group {group}")
    for kind in ("buildtool_depends", "build_depends", "exec_depends", "build_export_depends",
                 "test_depends"):
        for dep in getattr(pkg, kind):
            print(f"dep {kind} {dep.name}")
    print("valid")


if __name__ == "__main__":
    main()
