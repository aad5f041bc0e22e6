# rosdep keys ballscrew_ros needs that rosdistro's rosdep/python.yaml lacks (pip-only packages).
# Register once, from the repository root (doc/install.md):
#   echo "yaml file://$PWD/rosdep/ballscrew_ros.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/50-ballscrew_ros.list && rosdep update
python3-mcap-pip:
  debian:
    pip:
      packages: [mcap]
  ubuntu:
    pip:
      packages: [mcap]
python3-foxglove-sdk-pip:
  debian:
    pip:
      packages: [foxglove-sdk]
  ubuntu:
    pip:
      packages: [foxglove-sdk]
python3-scikit-fuzzy-pip:
  debian:
    pip:
      packages: [scikit-fuzzy]
  ubuntu:
    pip:
      packages: [scikit-fuzzy]
