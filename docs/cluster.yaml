# A Ray cluster for auv-gym sweeps (`ray up docs/cluster.yaml`), an example on AWS: one head node and up
# to 8 autoscaled CPU workers. The recipe and the commands are in docs/sweeps.md. Every node installs the
# repository, synced from where `ray up` runs, into the same Python as the head, so a run's task imports
# the same auv_gym and baselines everywhere. Nothing else is shared: a run returns its files to the driver
# through Ray, so the nodes need no shared file system.
cluster_name: auv-gym

max_workers: 8
upscaling_speed: 1.0
idle_timeout_minutes: 10

provider:
  type: aws
  region: eu-west-1
  cache_stopped_nodes: false

auth:
  ssh_user: ubuntu

available_node_types:
  head:
    resources: {}
    node_config:
      InstanceType: c6i.2xlarge   # 8 vCPUs: the driver, and a few runs itself
      ImageId: ami-XXXXXXXXXXXXXXXXX   # an Ubuntu 22.04 or 24.04 image of the region
      BlockDeviceMappings:
        - DeviceName: /dev/sda1
          Ebs: {VolumeSize: 100}
  worker:
    min_workers: 0
    max_workers: 8
    resources: {}
    node_config:
      InstanceType: c6i.4xlarge   # 16 vCPUs: 16 runs at a time with the specs' resources.cpus = 1
      ImageId: ami-XXXXXXXXXXXXXXXXX
      InstanceMarketOptions: {MarketType: spot}   # cheaper; a reclaimed node's runs are retried elsewhere

head_node_type: head

# The repository (run `ray up` from its root), on every node.
file_mounts:
  /home/ubuntu/auv-gym: .
rsync_exclude: [".venv", "runs", "**/__pycache__", ".git"]

# The same install command as the README, plus the ray extra.
setup_commands:
  - sudo apt-get update -q && sudo apt-get install -q -y python3-venv
  - python3 -m venv ~/venv && ~/venv/bin/pip install -q -e "/home/ubuntu/auv-gym[rl,plot,ray]" torch==2.13.0

head_start_ray_commands:
  - ~/venv/bin/ray stop
  - RAY_DISABLE_USAGE_STATS=1 ~/venv/bin/ray start --head --port=6379 --ray-client-server-port=10001
    --autoscaling-config=~/ray_bootstrap_config.yaml --include-dashboard=false

worker_start_ray_commands:
  - ~/venv/bin/ray stop
  - RAY_DISABLE_USAGE_STATS=1 ~/venv/bin/ray start --address=$RAY_HEAD_IP:6379
