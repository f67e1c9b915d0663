# colcon does not descend into a folder that is itself a package: with package.xml at the
# repository root, a plain `colcon build` finds only nip_twin and skips nip_twin_msgs.
# Use: COLCON_DEFAULTS_FILE=$PWD/colcon_defaults.yaml colcon build
# (or name both: colcon build --base-paths . nip_twin_msgs)
build:
  base-paths: [".", "nip_twin_msgs"]
test:
  base-paths: [".", "nip_twin_msgs"]
list:
  base-paths: [".", "nip_twin_msgs"]
