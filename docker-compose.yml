# The urban mission with every program in its own container: world-sim is the Zenoh router,
# five agents connect to it by service name. Multicast does not cross container boundaries, so
# every program gets explicit endpoints and --no-multicast-scouting.
#
#   docker compose up --build        results land in ./runs/compose (metrics.json, track.csv)
#
# The agents use the same --mission-id as world-sim; world-sim waits up to 60 s for all five.
#
# Vehicles over MAVLink (profile "mavlink"; .env picks "sim" by default): world-sim only simulates
# three PX4-like vehicles, each agent flies its own over UDP and hears the others through a Zenoh
# router (`launcher router`), with no world-sim in between; real time from a common epoch.
#
#   EPOCH=$(( $(date +%s) + 30 )) COMPOSE_PROFILES=mavlink docker compose up --build
#                                    results land in ./runs/compose-mavlink
x-agent: &agent
  build: .
  image: tauswarm
  profiles: [sim]
  depends_on: [world-sim]
  restart: "no"

x-mav-agent: &mav-agent
  build: .
  image: tauswarm
  profiles: [mavlink]
  depends_on: [router]
  restart: "no"

services:
  world-sim:
    build: .
    image: tauswarm
    profiles: [sim]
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

  router:
    build: .
    image: tauswarm
    profiles: [mavlink]
    command: launcher router -l tcp/0.0.0.0:7447 --no-multicast-scouting

  mav-agent-1:
    <<: *mav-agent
    command: agent --id 1 /configs/crossing.toml --mission-id compose-mavlink -e tcp/router:7447 --no-multicast-scouting --vehicle mavlink:udpin:0.0.0.0:14540 --epoch ${EPOCH:-}
  mav-agent-2:
    <<: *mav-agent
    command: agent --id 2 /configs/crossing.toml --mission-id compose-mavlink -e tcp/router:7447 --no-multicast-scouting --vehicle mavlink:udpin:0.0.0.0:14541 --epoch ${EPOCH:-}
  mav-agent-3:
    <<: *mav-agent
    command: agent --id 3 /configs/crossing.toml --mission-id compose-mavlink -e tcp/router:7447 --no-multicast-scouting --vehicle mavlink:udpin:0.0.0.0:14542 --epoch ${EPOCH:-}

  mav-world:
    build: .
    image: tauswarm
    profiles: [mavlink]
    depends_on: [mav-agent-1, mav-agent-2, mav-agent-3]
    volumes:
      - ./runs:/runs
    command: >
      world-sim /configs/crossing.toml --uavs 3 --out /runs/compose-mavlink --mavlink 14540
      --mavlink-host mav-agent-1 --mavlink-host mav-agent-2 --mavlink-host mav-agent-3 --epoch ${EPOCH:-}
