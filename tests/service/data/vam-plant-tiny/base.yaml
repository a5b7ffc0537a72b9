# A tiny knowledge base for tests only: a few planner rules over whole-plant tags of
# "vam-plant" (PC130 gas-loop pressure, TC140 reactor exit temperature). Not a plant base.
format_version: 2
name: vam-plant-tiny
title: Whole VAM plant, tiny test base
version: "0.1.0"
description: Test base paired with the whole plant; MAL03 and two elements to move.
paired_simulator: vam-plant
planner:
  max_path_length: 8
  max_steps: 2
  max_causes: 1
  timeout_s: 10

documents:
  - {id: manual, title: "Whole VAM plant: a tiny test manual", path: docs/manual.md}

elements:
  - {id: C2H4-FEED, kind: feed, description: fresh ethylene supply header}
  - {id: FI101, kind: sensor, description: fresh ethylene flowmeter, tags: [FI101.PV]}
  - {id: PC130, kind: controller, description: gas-loop pressure controller, tags: [PC130.PV, PC130.SV, PC130.MV]}
  - {id: LOOP, kind: unit, description: the gas loop}
  - {id: TC140, kind: controller, description: reactor exit temperature controller, tags: [TC140.PV, TC140.SV, TC140.MV]}
  - {id: REACTOR, kind: unit, description: the reactor}

controllers:
  - id: PC130
    pv: PC130.PV
    sv: PC130.SV
    mv: PC130.MV
    action: reverse
    modes: [AUTO, MAN]
    normal_mode: AUTO
    citations:
      - {document: manual, section: pressure, excerpt: "PC130 is reverse acting: when the loop pressure rises it closes PCV101."}
  - id: TC140
    pv: TC140.PV
    sv: TC140.SV
    mv: TC140.MV
    action: reverse
    modes: [AUTO, MAN]
    normal_mode: AUTO
    citations:
      - {document: manual, section: reactor, excerpt: "TC140 holds the reactor exit temperature by the steam drum pressure."}

quantities:
  - {id: c2h4_supply_pressure, element: C2H4-FEED, unit: MPaG, description: fresh ethylene supply pressure}
  - {id: c2h4_feed_flow, element: FI101, unit: kmol/h, description: fresh ethylene flow through PCV101}
  - {id: fi101_reading, element: FI101, unit: kmol/h, description: FI101 reading}
  - {id: loop_pressure, element: LOOP, unit: MPaG, description: true gas-loop pressure}
  - {id: pc130_reading, element: PC130, unit: MPaG, description: PC130 reading}
  - {id: pc130_setpoint, element: PC130, unit: MPaG, description: PC130 set value}
  - {id: pc130_output, element: PC130, unit: kmol/h, description: PC130 output}
  - {id: tc140_setpoint, element: TC140, unit: degC, description: TC140 set value}
  - {id: reactor_temperature, element: REACTOR, unit: degC, description: reactor exit temperature}
  - {id: tc140_output, element: TC140, unit: degC, description: TC140 output (steam drum temperature)}
  - {id: c2h4_uptake, element: REACTOR, unit: kmol/h, description: ethylene the reactor consumes}

tags:
  - {tag: PC130.PV, quantity: pc130_reading, unit: MPaG, normal: 0.7812, band: 0.003, span: [-0.101325, 1.2776], protected: true, description: gas-loop pressure}
  - {tag: PC130.SV, quantity: pc130_setpoint, unit: MPaG, normal: 0.7812, band: 0.001, span: [-0.101325, 1.2776], description: PC130 set value}
  - {tag: PC130.MV, quantity: pc130_output, unit: kmol/h, normal: 50.1132, band: 1.0, span: [0.0, 453.6], description: PC130 output}
  - {tag: FI101.PV, quantity: fi101_reading, unit: kmol/h, normal: 50.1132, band: 2.0, span: [0.0, 150.0], description: fresh ethylene flow}
  - {tag: TC140.PV, quantity: reactor_temperature, unit: degC, normal: 159.17, band: 0.5, span: [0.0, 200.0], description: reactor exit temperature}
  - {tag: TC140.MV, quantity: tc140_output, unit: degC, normal: 135.02, band: 0.5, span: [110.0, 150.0], description: TC140 output}
  - {tag: TC140.SV, quantity: tc140_setpoint, unit: degC, normal: 159.17, band: 0.1, span: [0.0, 200.0], description: TC140 set value}

manipulables:
  - id: PC130.SV
    kind: setpoint
    tag: PC130.SV
    controller: PC130
    requires_mode: AUTO
    range: [0.70, 0.82]
    max_step: 0.05
    unit: MPaG
    cost: 1
    description: move the PC130 set point
    citations:
      - {document: manual, section: pressure, excerpt: "PC130.SV may be set up to 0.82 MPaG and moved by at most 0.05 MPa per minute."}
  - id: TC140.SV
    kind: setpoint
    tag: TC140.SV
    controller: TC140
    requires_mode: AUTO
    range: [150.0, 165.0]
    max_step: 2.0
    unit: degC
    cost: 3
    description: move the reactor exit temperature set point
    citations:
      - {document: manual, section: reactor, excerpt: "TC140.SV may be set between 150 and 165 degC and moved by at most 2 degC per minute."}

rules:
  - id: T01
    text: IF the fresh ethylene supply pressure rises THEN the fresh ethylene flow rises
    if: {quantity: c2h4_supply_pressure, direction: up}
    then: {quantity: c2h4_feed_flow, direction: up}
    delay: immediate
    citations:
      - {document: manual, section: pressure, excerpt: "When the fresh ethylene supply pressure rises, the flow through PCV101 and on FI101 rises at once."}
  - id: T02
    text: IF the fresh ethylene flow rises THEN the FI101 reading rises
    if: {quantity: c2h4_feed_flow, direction: up}
    then: {quantity: fi101_reading, direction: up}
    delay: immediate
    citations:
      - {document: manual, section: pressure, excerpt: "When the fresh ethylene supply pressure rises, the flow through PCV101 and on FI101 rises at once."}
  - id: T03
    text: IF the fresh ethylene flow rises THEN the gas-loop pressure rises
    if: {quantity: c2h4_feed_flow, direction: up}
    then: {quantity: loop_pressure, direction: up}
    delay: fast
    citations:
      - {document: manual, section: pressure, excerpt: "More fresh ethylene into the loop raises the gas-loop pressure."}
  - id: T04
    text: IF the gas-loop pressure rises THEN the PC130 reading rises
    if: {quantity: loop_pressure, direction: up}
    then: {quantity: pc130_reading, direction: up}
    delay: immediate
    citations:
      - {document: manual, section: pressure, excerpt: "PC130 reads the gas-loop pressure from its transmitter."}
  - id: T05
    text: IF the PC130 reading rises THEN PC130 closes PCV101
    if: {quantity: pc130_reading, direction: up}
    then: {quantity: pc130_output, direction: down}
    when: [{controller: PC130, mode: AUTO}]
    delay: fast
    citations:
      - {document: manual, section: pressure, excerpt: "PC130 is reverse acting: when the loop pressure rises it closes PCV101."}
  - id: T06
    text: IF PC130.SV is raised THEN PC130 opens PCV101
    if: {quantity: pc130_setpoint, direction: up}
    then: {quantity: pc130_output, direction: up}
    when: [{controller: PC130, mode: AUTO}]
    delay: immediate
    citations:
      - {document: manual, section: pressure, excerpt: "Raising PC130.SV makes PC130 open PCV101, and lowering it makes PC130 close PCV101."}
  - id: T07
    text: IF the PC130 output rises THEN the fresh ethylene flow rises
    if: {quantity: pc130_output, direction: up}
    then: {quantity: c2h4_feed_flow, direction: up}
    delay: immediate
    citations:
      - {document: manual, section: pressure, excerpt: "Fresh ethylene enters the gas loop through PCV101, which PC130 moves."}
  - id: T08
    text: IF TC140.SV is raised THEN the reactor consumes more ethylene
    if: {quantity: tc140_setpoint, direction: up}
    then: {quantity: c2h4_uptake, direction: up}
    when: [{controller: TC140, mode: AUTO}]
    delay: fast
    citations:
      - {document: manual, section: reactor, excerpt: "A hotter reactor consumes more ethylene, which lowers the gas-loop pressure."}
  - id: T09
    text: IF the reactor consumes more ethylene THEN the gas-loop pressure falls
    if: {quantity: c2h4_uptake, direction: up}
    then: {quantity: loop_pressure, direction: down}
    delay: fast
    citations:
      - {document: manual, section: reactor, excerpt: "A hotter reactor consumes more ethylene, which lowers the gas-loop pressure."}

malfunctions:
  - id: mal03
    title: Fresh C2H4 supply pressure change (MAL03)
    description: The fresh ethylene supply pressure steps or ramps to 90-120 % of normal.
    root: {quantity: c2h4_supply_pressure, direction: up}
    both_directions: true
    prior: 1
    symptoms:
      - {tag: FI101.PV, direction: up}
      - {tag: PC130.PV, direction: up}
      - {tag: PC130.MV, direction: down}
    citations:
      - {document: manual, section: pressure, excerpt: "When the fresh ethylene supply pressure rises, the flow through PCV101 and on FI101 rises at once."}
