# The urban mission with every program in its own container: world-sim is the Zenoh router,
# five agents connect to it by service name. Multicast does not cross container boundaries, so
# every program gets explicit endpoints and --no-multicast-scouting.
#
#   docker compose up --build        results land in ./runs/compose (metrics.json, track.csv)
#
# The agents use the same --mission-id as world-sim; world-sim waits up to 60 s for all five.
x-agent: &agent
  build: .
  image: tauswarm
  depends_on: [world-sim]
  restart: "no"

services:
  world-sim:
    build: .
    image: tauswarm
    command: >
      world-sim /configs/urban.toml --uavs 5 --mission-id compose --out /runs/compose
      -l tcp/0.0.0.0:7447 --no-multicast-scouting --ready-timeout 60
    volumes:
      - ./runs:/runs
    ports:
      - "7447:7447"

  agent-1:
    <<: *agent
    command: agent --id 1 /configs/urban.toml --mission-id compose -e tcp/world-sim:7447 --no-multicast-scouting --world-timeout 60
  agent-2:
    <<: *agent
    command: agent --id 2 /configs/urban.toml --mission-id compose -e tcp/world-sim:7447 --no-multicast-scouting --world-timeout 60
  agent-3:
    <<: *agent
    command: agent --id 3 /configs/urban.toml --mission-id compose -e tcp/world-sim:7447 --no-multicast-scouting --world-timeout 60
  agent-4:
    <<: *agent
    command: agent --id 4 /configs/urban.toml --mission-id compose -e tcp/world-sim:7447 --no-multicast-scouting --world-timeout 60
  agent-5:
    <<: *agent
    command: agent --id 5 /configs/urban.toml --mission-id compose -e tcp/world-sim:7447 --no-multicast-scouting --world-timeout 60
