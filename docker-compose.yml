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
#
# Two sites in TLS (profile "sites"): each site has its own Zenoh router, the agents that fly from
# it connect to it, and the two routers link to each other (`launcher certs --site`: mutual TLS
# and access control everywhere; the first service writes the certificates into ./certs, replacing
# any there). world-sim again only simulates the three vehicles over MAVLink.
#
#   EPOCH=$(( $(date +%s) + 40 )) COMPOSE_PROFILES=sites docker compose up --build
#                                    results land in ./runs/compose-sites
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

x-site-agent: &site-agent
  build: .
  image: tauswarm
  profiles: [sites]
  volumes: [./certs:/certs]
  restart: "no"

x-site-router: &site-router
  build: .
  image: tauswarm
  profiles: [sites]
  volumes: [./certs:/certs]
  depends_on: {certs: {condition: service_completed_successfully}}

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

  certs:
    build: .
    image: tauswarm
    profiles: [sites]
    volumes: [./certs:/certs]
    command: launcher certs /certs --uavs 3 --site 1-2@router-a --site 3@router-b --force

  router-a:
    <<: *site-router
    command: launcher router -c /certs/router-1.json5
  router-b:
    <<: *site-router
    command: launcher router -c /certs/router-2.json5

  site-agent-1:
    <<: *site-agent
    depends_on: [router-a]
    command: agent --id 1 /configs/crossing.toml --mission-id compose-sites -c /certs/agent-1.json5 --vehicle mavlink:udpin:0.0.0.0:14540 --epoch ${EPOCH:-}
  site-agent-2:
    <<: *site-agent
    depends_on: [router-a]
    command: agent --id 2 /configs/crossing.toml --mission-id compose-sites -c /certs/agent-2.json5 --vehicle mavlink:udpin:0.0.0.0:14541 --epoch ${EPOCH:-}
  site-agent-3:
    <<: *site-agent
    depends_on: [router-b]
    command: agent --id 3 /configs/crossing.toml --mission-id compose-sites -c /certs/agent-3.json5 --vehicle mavlink:udpin:0.0.0.0:14542 --epoch ${EPOCH:-}

  site-world:
    build: .
    image: tauswarm
    profiles: [sites]
    depends_on: [site-agent-1, site-agent-2, site-agent-3]
    volumes:
      - ./runs:/runs
    command: >
      world-sim /configs/crossing.toml --uavs 3 --out /runs/compose-sites --mavlink 14540
      --mavlink-host site-agent-1 --mavlink-host site-agent-2 --mavlink-host site-agent-3 --epoch ${EPOCH:-}
