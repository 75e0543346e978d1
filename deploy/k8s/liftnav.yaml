# LiftNav on Kubernetes, written by `liftnav deploy k8s` from liftnav/service_registry.py: regenerate, do not edit.
apiVersion: v1
kind: ConfigMap
metadata:
  name: liftnav-zenohd-config
  labels:
    app.kubernetes.io/name: zenohd
    app.kubernetes.io/part-of: liftnav
data:
  router.json5: "{\n  \"mode\": \"router\",\n  \"listen\": {\n    \"endpoints\": [\n      \"tls/0.0.0.0:7447\"\n    ]\n  },\n\
    \  \"scouting\": {\n    \"multicast\": {\n      \"enabled\": false\n    }\n  },\n  \"transport\": {\n    \"link\": {\n\
    \      \"protocols\": [\n        \"tls\"\n      ],\n      \"tls\": {\n        \"root_ca_certificate\": \"/etc/zenoh/certs/ca.pem\"\
    ,\n        \"listen_certificate\": \"/etc/zenoh/certs/router.pem\",\n        \"listen_private_key\": \"/etc/zenoh/certs/router-key.pem\"\
    ,\n        \"enable_mtls\": true\n      }\n    }\n  },\n  \"access_control\": {\n    \"enabled\": true,\n    \"default_permission\"\
    : \"deny\",\n    \"rules\": [\n      {\n        \"id\": \"mapper-ingress-put\",\n        \"messages\": [\n          \"\
    put\"\n        ],\n        \"flows\": [\n          \"ingress\"\n        ],\n        \"permission\": \"allow\",\n     \
    \   \"key_exprs\": [\n          \"liftnav/v1/*/map/slices\",\n          \"liftnav/v1/*/map/depth\",\n          \"liftnav/v1/*/map/people\"\
    ,\n          \"liftnav/v1/*/map/moving\"\n        ]\n      },\n      {\n        \"id\": \"mapper-egress-declare_subscriber\"\
    ,\n        \"messages\": [\n          \"declare_subscriber\"\n        ],\n        \"flows\": [\n          \"egress\"\n\
    \        ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/map/slices\",\n  \
    \        \"liftnav/v1/*/map/depth\",\n          \"liftnav/v1/*/map/people\",\n          \"liftnav/v1/*/map/moving\"\n\
    \        ]\n      },\n      {\n        \"id\": \"mapper-ingress-declare_subscriber\",\n        \"messages\": [\n     \
    \     \"declare_subscriber\"\n        ],\n        \"flows\": [\n          \"ingress\"\n        ],\n        \"permission\"\
    : \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/rgbd\",\n          \"liftnav/v1/*/detections\",\n   \
    \       \"liftnav/v1/*/pose/corrections\"\n        ]\n      },\n      {\n        \"id\": \"mapper-egress-put\",\n    \
    \    \"messages\": [\n          \"put\"\n        ],\n        \"flows\": [\n          \"egress\"\n        ],\n        \"\
    permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/rgbd\",\n          \"liftnav/v1/*/detections\"\
    ,\n          \"liftnav/v1/*/pose/corrections\"\n        ]\n      },\n      {\n        \"id\": \"mapper-ingress-declare_queryable-reply\"\
    ,\n        \"messages\": [\n          \"declare_queryable\",\n          \"reply\"\n        ],\n        \"flows\": [\n\
    \          \"ingress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/map/slices\"\
    ,\n          \"liftnav/v1/*/map/depth\",\n          \"liftnav/v1/*/map/snapshot\",\n          \"liftnav/v1/*/map/view\"\
    ,\n          \"liftnav/v1/@status/mapper/*\"\n        ]\n      },\n      {\n        \"id\": \"mapper-egress-query\",\n\
    \        \"messages\": [\n          \"query\"\n        ],\n        \"flows\": [\n          \"egress\"\n        ],\n  \
    \      \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/map/slices\",\n          \"liftnav/v1/*/map/depth\"\
    ,\n          \"liftnav/v1/*/map/snapshot\",\n          \"liftnav/v1/*/map/view\",\n          \"liftnav/v1/@status/mapper/*\"\
    \n        ]\n      },\n      {\n        \"id\": \"mapper-ingress-liveliness_token\",\n        \"messages\": [\n      \
    \    \"liveliness_token\"\n        ],\n        \"flows\": [\n          \"ingress\"\n        ],\n        \"permission\"\
    : \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/@alive/mapper/*\"\n        ]\n      },\n      {\n     \
    \   \"id\": \"mapper-ingress-liveliness_query\",\n        \"messages\": [\n          \"liveliness_query\"\n        ],\n\
    \        \"flows\": [\n          \"ingress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n\
    \          \"liftnav/v1/@alive/mapper/*\"\n        ]\n      },\n      {\n        \"id\": \"mapper-egress-liveliness_token\"\
    ,\n        \"messages\": [\n          \"liveliness_token\"\n        ],\n        \"flows\": [\n          \"egress\"\n \
    \       ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/@alive/mapper/*\"\n \
    \       ]\n      },\n      {\n        \"id\": \"detector-ingress-put\",\n        \"messages\": [\n          \"put\"\n\
    \        ],\n        \"flows\": [\n          \"ingress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\"\
    : [\n          \"liftnav/v1/*/detections\"\n        ]\n      },\n      {\n        \"id\": \"detector-egress-declare_subscriber\"\
    ,\n        \"messages\": [\n          \"declare_subscriber\"\n        ],\n        \"flows\": [\n          \"egress\"\n\
    \        ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/detections\"\n   \
    \     ]\n      },\n      {\n        \"id\": \"detector-ingress-declare_subscriber\",\n        \"messages\": [\n      \
    \    \"declare_subscriber\"\n        ],\n        \"flows\": [\n          \"ingress\"\n        ],\n        \"permission\"\
    : \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/rgbd\"\n        ]\n      },\n      {\n        \"id\"\
    : \"detector-egress-put\",\n        \"messages\": [\n          \"put\"\n        ],\n        \"flows\": [\n          \"\
    egress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/rgbd\"\n\
    \        ]\n      },\n      {\n        \"id\": \"detector-ingress-declare_queryable-reply\",\n        \"messages\": [\n\
    \          \"declare_queryable\",\n          \"reply\"\n        ],\n        \"flows\": [\n          \"ingress\"\n    \
    \    ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/@status/detector/*\"\n \
    \       ]\n      },\n      {\n        \"id\": \"detector-egress-query\",\n        \"messages\": [\n          \"query\"\
    \n        ],\n        \"flows\": [\n          \"egress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\"\
    : [\n          \"liftnav/v1/@status/detector/*\"\n        ]\n      },\n      {\n        \"id\": \"detector-ingress-liveliness_token\"\
    ,\n        \"messages\": [\n          \"liveliness_token\"\n        ],\n        \"flows\": [\n          \"ingress\"\n\
    \        ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/@alive/detector/*\"\n\
    \        ]\n      },\n      {\n        \"id\": \"detector-ingress-liveliness_query\",\n        \"messages\": [\n     \
    \     \"liveliness_query\"\n        ],\n        \"flows\": [\n          \"ingress\"\n        ],\n        \"permission\"\
    : \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/@alive/detector/*\"\n        ]\n      },\n      {\n   \
    \     \"id\": \"detector-egress-liveliness_token\",\n        \"messages\": [\n          \"liveliness_token\"\n       \
    \ ],\n        \"flows\": [\n          \"egress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\"\
    : [\n          \"liftnav/v1/@alive/detector/*\"\n        ]\n      },\n      {\n        \"id\": \"lifter-ingress-put\"\
    ,\n        \"messages\": [\n          \"put\"\n        ],\n        \"flows\": [\n          \"ingress\"\n        ],\n \
    \       \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/objects\",\n          \"liftnav/v1/*/objects/changes\"\
    \n        ]\n      },\n      {\n        \"id\": \"lifter-egress-declare_subscriber\",\n        \"messages\": [\n     \
    \     \"declare_subscriber\"\n        ],\n        \"flows\": [\n          \"egress\"\n        ],\n        \"permission\"\
    : \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/objects\",\n          \"liftnav/v1/*/objects/changes\"\
    \n        ]\n      },\n      {\n        \"id\": \"lifter-ingress-declare_subscriber\",\n        \"messages\": [\n    \
    \      \"declare_subscriber\"\n        ],\n        \"flows\": [\n          \"ingress\"\n        ],\n        \"permission\"\
    : \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/detections\",\n          \"liftnav/v1/*/map/depth\",\n\
    \          \"liftnav/v1/*/pose/corrections\"\n        ]\n      },\n      {\n        \"id\": \"lifter-egress-put\",\n \
    \       \"messages\": [\n          \"put\"\n        ],\n        \"flows\": [\n          \"egress\"\n        ],\n     \
    \   \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/detections\",\n          \"liftnav/v1/*/map/depth\"\
    ,\n          \"liftnav/v1/*/pose/corrections\"\n        ]\n      },\n      {\n        \"id\": \"lifter-ingress-declare_queryable-reply\"\
    ,\n        \"messages\": [\n          \"declare_queryable\",\n          \"reply\"\n        ],\n        \"flows\": [\n\
    \          \"ingress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/objects\"\
    ,\n          \"liftnav/v1/*/objects/history\",\n          \"liftnav/v1/@status/lifter/*\"\n        ]\n      },\n     \
    \ {\n        \"id\": \"lifter-egress-query\",\n        \"messages\": [\n          \"query\"\n        ],\n        \"flows\"\
    : [\n          \"egress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/objects\"\
    ,\n          \"liftnav/v1/*/objects/history\",\n          \"liftnav/v1/@status/lifter/*\"\n        ]\n      },\n     \
    \ {\n        \"id\": \"lifter-ingress-liveliness_token\",\n        \"messages\": [\n          \"liveliness_token\"\n \
    \       ],\n        \"flows\": [\n          \"ingress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\"\
    : [\n          \"liftnav/v1/@alive/lifter/*\"\n        ]\n      },\n      {\n        \"id\": \"lifter-ingress-liveliness_query\"\
    ,\n        \"messages\": [\n          \"liveliness_query\"\n        ],\n        \"flows\": [\n          \"ingress\"\n\
    \        ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/@alive/lifter/*\"\n\
    \        ]\n      },\n      {\n        \"id\": \"lifter-egress-liveliness_token\",\n        \"messages\": [\n        \
    \  \"liveliness_token\"\n        ],\n        \"flows\": [\n          \"egress\"\n        ],\n        \"permission\": \"\
    allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/@alive/lifter/*\"\n        ]\n      },\n      {\n        \"\
    id\": \"planner-ingress-declare_subscriber\",\n        \"messages\": [\n          \"declare_subscriber\"\n        ],\n\
    \        \"flows\": [\n          \"ingress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n\
    \          \"liftnav/v1/*/map/slices\",\n          \"liftnav/v1/*/objects\",\n          \"liftnav/v1/*/map/people\",\n\
    \          \"liftnav/v1/*/map/moving\"\n        ]\n      },\n      {\n        \"id\": \"planner-egress-put\",\n      \
    \  \"messages\": [\n          \"put\"\n        ],\n        \"flows\": [\n          \"egress\"\n        ],\n        \"\
    permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/map/slices\",\n          \"liftnav/v1/*/objects\"\
    ,\n          \"liftnav/v1/*/map/people\",\n          \"liftnav/v1/*/map/moving\"\n        ]\n      },\n      {\n     \
    \   \"id\": \"planner-ingress-declare_queryable-reply\",\n        \"messages\": [\n          \"declare_queryable\",\n\
    \          \"reply\"\n        ],\n        \"flows\": [\n          \"ingress\"\n        ],\n        \"permission\": \"\
    allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/plan\",\n          \"liftnav/v1/*/plan/check\",\n       \
    \   \"liftnav/v1/@status/planner/*\"\n        ]\n      },\n      {\n        \"id\": \"planner-egress-query\",\n      \
    \  \"messages\": [\n          \"query\"\n        ],\n        \"flows\": [\n          \"egress\"\n        ],\n        \"\
    permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/plan\",\n          \"liftnav/v1/*/plan/check\"\
    ,\n          \"liftnav/v1/@status/planner/*\"\n        ]\n      },\n      {\n        \"id\": \"planner-ingress-query\"\
    ,\n        \"messages\": [\n          \"query\"\n        ],\n        \"flows\": [\n          \"ingress\"\n        ],\n\
    \        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/map/slices\"\n        ]\n    \
    \  },\n      {\n        \"id\": \"planner-egress-declare_queryable-reply\",\n        \"messages\": [\n          \"declare_queryable\"\
    ,\n          \"reply\"\n        ],\n        \"flows\": [\n          \"egress\"\n        ],\n        \"permission\": \"\
    allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/map/slices\"\n        ]\n      },\n      {\n        \"id\"\
    : \"planner-ingress-liveliness_token\",\n        \"messages\": [\n          \"liveliness_token\"\n        ],\n       \
    \ \"flows\": [\n          \"ingress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n    \
    \      \"liftnav/v1/@alive/planner/*\"\n        ]\n      },\n      {\n        \"id\": \"planner-ingress-liveliness_query\"\
    ,\n        \"messages\": [\n          \"liveliness_query\"\n        ],\n        \"flows\": [\n          \"ingress\"\n\
    \        ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/@alive/planner/*\"\n\
    \        ]\n      },\n      {\n        \"id\": \"planner-egress-liveliness_token\",\n        \"messages\": [\n       \
    \   \"liveliness_token\"\n        ],\n        \"flows\": [\n          \"egress\"\n        ],\n        \"permission\":\
    \ \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/@alive/planner/*\"\n        ]\n      },\n      {\n    \
    \    \"id\": \"navigator-ingress-put\",\n        \"messages\": [\n          \"put\"\n        ],\n        \"flows\": [\n\
    \          \"ingress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/trajectory\"\
    ,\n          \"liftnav/v1/*/goal/cancel\",\n          \"liftnav/v1/*/goal/state\"\n        ]\n      },\n      {\n    \
    \    \"id\": \"navigator-egress-declare_subscriber\",\n        \"messages\": [\n          \"declare_subscriber\"\n   \
    \     ],\n        \"flows\": [\n          \"egress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\"\
    : [\n          \"liftnav/v1/*/trajectory\",\n          \"liftnav/v1/*/goal/cancel\",\n          \"liftnav/v1/*/goal/state\"\
    \n        ]\n      },\n      {\n        \"id\": \"navigator-ingress-declare_subscriber\",\n        \"messages\": [\n \
    \         \"declare_subscriber\"\n        ],\n        \"flows\": [\n          \"ingress\"\n        ],\n        \"permission\"\
    : \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/pose\",\n          \"liftnav/v1/*/objects\",\n      \
    \    \"liftnav/v1/*/map/slices\",\n          \"liftnav/v1/*/map/people\",\n          \"liftnav/v1/*/goal/progress\"\n\
    \        ]\n      },\n      {\n        \"id\": \"navigator-egress-put\",\n        \"messages\": [\n          \"put\"\n\
    \        ],\n        \"flows\": [\n          \"egress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\"\
    : [\n          \"liftnav/v1/*/pose\",\n          \"liftnav/v1/*/objects\",\n          \"liftnav/v1/*/map/slices\",\n \
    \         \"liftnav/v1/*/map/people\",\n          \"liftnav/v1/*/goal/progress\"\n        ]\n      },\n      {\n     \
    \   \"id\": \"navigator-ingress-declare_queryable-reply\",\n        \"messages\": [\n          \"declare_queryable\",\n\
    \          \"reply\"\n        ],\n        \"flows\": [\n          \"ingress\"\n        ],\n        \"permission\": \"\
    allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/navigate\",\n          \"liftnav/v1/*/navigate/cancel\",\n\
    \          \"liftnav/v1/*/goals\",\n          \"liftnav/v1/@status/navigator/*\"\n        ]\n      },\n      {\n     \
    \   \"id\": \"navigator-egress-query\",\n        \"messages\": [\n          \"query\"\n        ],\n        \"flows\":\
    \ [\n          \"egress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/navigate\"\
    ,\n          \"liftnav/v1/*/navigate/cancel\",\n          \"liftnav/v1/*/goals\",\n          \"liftnav/v1/@status/navigator/*\"\
    \n        ]\n      },\n      {\n        \"id\": \"navigator-ingress-query\",\n        \"messages\": [\n          \"query\"\
    \n        ],\n        \"flows\": [\n          \"ingress\"\n        ],\n        \"permission\": \"allow\",\n        \"\
    key_exprs\": [\n          \"liftnav/v1/*/plan\",\n          \"liftnav/v1/*/plan/check\"\n        ]\n      },\n      {\n\
    \        \"id\": \"navigator-egress-declare_queryable-reply\",\n        \"messages\": [\n          \"declare_queryable\"\
    ,\n          \"reply\"\n        ],\n        \"flows\": [\n          \"egress\"\n        ],\n        \"permission\": \"\
    allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/plan\",\n          \"liftnav/v1/*/plan/check\"\n        ]\n\
    \      },\n      {\n        \"id\": \"navigator-ingress-liveliness_token\",\n        \"messages\": [\n          \"liveliness_token\"\
    \n        ],\n        \"flows\": [\n          \"ingress\"\n        ],\n        \"permission\": \"allow\",\n        \"\
    key_exprs\": [\n          \"liftnav/v1/@alive/navigator/*\"\n        ]\n      },\n      {\n        \"id\": \"navigator-ingress-liveliness_query\"\
    ,\n        \"messages\": [\n          \"liveliness_query\"\n        ],\n        \"flows\": [\n          \"ingress\"\n\
    \        ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/@alive/navigator/*\"\
    \n        ]\n      },\n      {\n        \"id\": \"navigator-egress-liveliness_token\",\n        \"messages\": [\n    \
    \      \"liveliness_token\"\n        ],\n        \"flows\": [\n          \"egress\"\n        ],\n        \"permission\"\
    : \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/@alive/navigator/*\"\n        ]\n      },\n      {\n  \
    \      \"id\": \"gateway-ingress-declare_subscriber\",\n        \"messages\": [\n          \"declare_subscriber\"\n  \
    \      ],\n        \"flows\": [\n          \"ingress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\"\
    : [\n          \"liftnav/v1/*/pose\",\n          \"liftnav/v1/*/objects\",\n          \"liftnav/v1/*/map/slices\",\n \
    \         \"liftnav/v1/*/goal/state\",\n          \"liftnav/v1/*/rgbd\",\n          \"liftnav/v1/*/objects/changes\"\n\
    \        ]\n      },\n      {\n        \"id\": \"gateway-egress-put\",\n        \"messages\": [\n          \"put\"\n \
    \       ],\n        \"flows\": [\n          \"egress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\"\
    : [\n          \"liftnav/v1/*/pose\",\n          \"liftnav/v1/*/objects\",\n          \"liftnav/v1/*/map/slices\",\n \
    \         \"liftnav/v1/*/goal/state\",\n          \"liftnav/v1/*/rgbd\",\n          \"liftnav/v1/*/objects/changes\"\n\
    \        ]\n      },\n      {\n        \"id\": \"gateway-ingress-declare_queryable-reply\",\n        \"messages\": [\n\
    \          \"declare_queryable\",\n          \"reply\"\n        ],\n        \"flows\": [\n          \"ingress\"\n    \
    \    ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/goals/ask\",\n       \
    \   \"liftnav/v1/@status/gateway/*\"\n        ]\n      },\n      {\n        \"id\": \"gateway-egress-query\",\n      \
    \  \"messages\": [\n          \"query\"\n        ],\n        \"flows\": [\n          \"egress\"\n        ],\n        \"\
    permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/goals/ask\",\n          \"liftnav/v1/@status/gateway/*\"\
    \n        ]\n      },\n      {\n        \"id\": \"gateway-ingress-query\",\n        \"messages\": [\n          \"query\"\
    \n        ],\n        \"flows\": [\n          \"ingress\"\n        ],\n        \"permission\": \"allow\",\n        \"\
    key_exprs\": [\n          \"liftnav/v1/*/objects\",\n          \"liftnav/v1/*/objects/history\",\n          \"liftnav/v1/*/plan\"\
    ,\n          \"liftnav/v1/*/navigate\",\n          \"liftnav/v1/*/navigate/cancel\",\n          \"liftnav/v1/*/goals\"\
    ,\n          \"liftnav/v1/*/map/slices\",\n          \"liftnav/v1/*/map/snapshot\",\n          \"liftnav/v1/*/map/view\"\
    ,\n          \"liftnav/v1/*/gs/render\",\n          \"liftnav/v1/*/gs/ply\",\n          \"liftnav/v1/@status/**\"\n  \
    \      ]\n      },\n      {\n        \"id\": \"gateway-egress-declare_queryable-reply\",\n        \"messages\": [\n  \
    \        \"declare_queryable\",\n          \"reply\"\n        ],\n        \"flows\": [\n          \"egress\"\n       \
    \ ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/objects\",\n          \"\
    liftnav/v1/*/objects/history\",\n          \"liftnav/v1/*/plan\",\n          \"liftnav/v1/*/navigate\",\n          \"\
    liftnav/v1/*/navigate/cancel\",\n          \"liftnav/v1/*/goals\",\n          \"liftnav/v1/*/map/slices\",\n         \
    \ \"liftnav/v1/*/map/snapshot\",\n          \"liftnav/v1/*/map/view\",\n          \"liftnav/v1/*/gs/render\",\n      \
    \    \"liftnav/v1/*/gs/ply\",\n          \"liftnav/v1/@status/**\"\n        ]\n      },\n      {\n        \"id\": \"gateway-ingress-liveliness_token\"\
    ,\n        \"messages\": [\n          \"liveliness_token\"\n        ],\n        \"flows\": [\n          \"ingress\"\n\
    \        ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/@alive/gateway/*\"\n\
    \        ]\n      },\n      {\n        \"id\": \"gateway-ingress-liveliness_query\",\n        \"messages\": [\n      \
    \    \"liveliness_query\"\n        ],\n        \"flows\": [\n          \"ingress\"\n        ],\n        \"permission\"\
    : \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/@alive/**\"\n        ]\n      },\n      {\n        \"id\"\
    : \"gateway-egress-liveliness_token\",\n        \"messages\": [\n          \"liveliness_token\"\n        ],\n        \"\
    flows\": [\n          \"egress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n         \
    \ \"liftnav/v1/@alive/**\"\n        ]\n      },\n      {\n        \"id\": \"ros2bridge-ingress-put\",\n        \"messages\"\
    : [\n          \"put\"\n        ],\n        \"flows\": [\n          \"ingress\"\n        ],\n        \"permission\": \"\
    allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/rgbd\",\n          \"liftnav/v1/*/pose\",\n          \"liftnav/v1/*/pose/corrections\"\
    \n        ]\n      },\n      {\n        \"id\": \"ros2bridge-egress-declare_subscriber\",\n        \"messages\": [\n \
    \         \"declare_subscriber\"\n        ],\n        \"flows\": [\n          \"egress\"\n        ],\n        \"permission\"\
    : \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/rgbd\",\n          \"liftnav/v1/*/pose\",\n         \
    \ \"liftnav/v1/*/pose/corrections\"\n        ]\n      },\n      {\n        \"id\": \"ros2bridge-ingress-declare_subscriber\"\
    ,\n        \"messages\": [\n          \"declare_subscriber\"\n        ],\n        \"flows\": [\n          \"ingress\"\n\
    \        ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/trajectory\",\n  \
    \        \"liftnav/v1/*/objects\",\n          \"liftnav/v1/*/map/slices\",\n          \"liftnav/v1/*/goal/state\"\n  \
    \      ]\n      },\n      {\n        \"id\": \"ros2bridge-egress-put\",\n        \"messages\": [\n          \"put\"\n\
    \        ],\n        \"flows\": [\n          \"egress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\"\
    : [\n          \"liftnav/v1/*/trajectory\",\n          \"liftnav/v1/*/objects\",\n          \"liftnav/v1/*/map/slices\"\
    ,\n          \"liftnav/v1/*/goal/state\"\n        ]\n      },\n      {\n        \"id\": \"ros2bridge-ingress-declare_queryable-reply\"\
    ,\n        \"messages\": [\n          \"declare_queryable\",\n          \"reply\"\n        ],\n        \"flows\": [\n\
    \          \"ingress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/@status/ros2bridge/*\"\
    \n        ]\n      },\n      {\n        \"id\": \"ros2bridge-egress-query\",\n        \"messages\": [\n          \"query\"\
    \n        ],\n        \"flows\": [\n          \"egress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\"\
    : [\n          \"liftnav/v1/@status/ros2bridge/*\"\n        ]\n      },\n      {\n        \"id\": \"ros2bridge-ingress-query\"\
    ,\n        \"messages\": [\n          \"query\"\n        ],\n        \"flows\": [\n          \"ingress\"\n        ],\n\
    \        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/goals/ask\",\n          \"liftnav/v1/*/navigate/cancel\"\
    ,\n          \"liftnav/v1/*/goals\"\n        ]\n      },\n      {\n        \"id\": \"ros2bridge-egress-declare_queryable-reply\"\
    ,\n        \"messages\": [\n          \"declare_queryable\",\n          \"reply\"\n        ],\n        \"flows\": [\n\
    \          \"egress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/goals/ask\"\
    ,\n          \"liftnav/v1/*/navigate/cancel\",\n          \"liftnav/v1/*/goals\"\n        ]\n      },\n      {\n     \
    \   \"id\": \"ros2bridge-ingress-liveliness_token\",\n        \"messages\": [\n          \"liveliness_token\"\n      \
    \  ],\n        \"flows\": [\n          \"ingress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\"\
    : [\n          \"liftnav/v1/@alive/ros2bridge/*\"\n        ]\n      },\n      {\n        \"id\": \"ros2bridge-ingress-liveliness_query\"\
    ,\n        \"messages\": [\n          \"liveliness_query\"\n        ],\n        \"flows\": [\n          \"ingress\"\n\
    \        ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/@alive/ros2bridge/*\"\
    \n        ]\n      },\n      {\n        \"id\": \"ros2bridge-egress-liveliness_token\",\n        \"messages\": [\n   \
    \       \"liveliness_token\"\n        ],\n        \"flows\": [\n          \"egress\"\n        ],\n        \"permission\"\
    : \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/@alive/ros2bridge/*\"\n        ]\n      },\n      {\n \
    \       \"id\": \"splatter-ingress-declare_subscriber\",\n        \"messages\": [\n          \"declare_subscriber\"\n\
    \        ],\n        \"flows\": [\n          \"ingress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\"\
    : [\n          \"liftnav/v1/*/rgbd\",\n          \"liftnav/v1/*/detections\"\n        ]\n      },\n      {\n        \"\
    id\": \"splatter-egress-put\",\n        \"messages\": [\n          \"put\"\n        ],\n        \"flows\": [\n       \
    \   \"egress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/rgbd\"\
    ,\n          \"liftnav/v1/*/detections\"\n        ]\n      },\n      {\n        \"id\": \"splatter-ingress-declare_queryable-reply\"\
    ,\n        \"messages\": [\n          \"declare_queryable\",\n          \"reply\"\n        ],\n        \"flows\": [\n\
    \          \"ingress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/gs/render\"\
    ,\n          \"liftnav/v1/*/gs/snapshot\",\n          \"liftnav/v1/*/gs/ply\",\n          \"liftnav/v1/@status/splatter/*\"\
    \n        ]\n      },\n      {\n        \"id\": \"splatter-egress-query\",\n        \"messages\": [\n          \"query\"\
    \n        ],\n        \"flows\": [\n          \"egress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\"\
    : [\n          \"liftnav/v1/*/gs/render\",\n          \"liftnav/v1/*/gs/snapshot\",\n          \"liftnav/v1/*/gs/ply\"\
    ,\n          \"liftnav/v1/@status/splatter/*\"\n        ]\n      },\n      {\n        \"id\": \"splatter-ingress-liveliness_token\"\
    ,\n        \"messages\": [\n          \"liveliness_token\"\n        ],\n        \"flows\": [\n          \"ingress\"\n\
    \        ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/@alive/splatter/*\"\n\
    \        ]\n      },\n      {\n        \"id\": \"splatter-ingress-liveliness_query\",\n        \"messages\": [\n     \
    \     \"liveliness_query\"\n        ],\n        \"flows\": [\n          \"ingress\"\n        ],\n        \"permission\"\
    : \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/@alive/splatter/*\"\n        ]\n      },\n      {\n   \
    \     \"id\": \"splatter-egress-liveliness_token\",\n        \"messages\": [\n          \"liveliness_token\"\n       \
    \ ],\n        \"flows\": [\n          \"egress\"\n        ],\n        \"permission\": \"allow\",\n        \"key_exprs\"\
    : [\n          \"liftnav/v1/@alive/splatter/*\"\n        ]\n      },\n      {\n        \"id\": \"player-ingress-put\"\
    ,\n        \"messages\": [\n          \"put\"\n        ],\n        \"flows\": [\n          \"ingress\"\n        ],\n \
    \       \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/rgbd\",\n          \"liftnav/v1/*/pose\"\
    ,\n          \"liftnav/v1/*/pose/corrections\"\n        ]\n      },\n      {\n        \"id\": \"player-egress-declare_subscriber\"\
    ,\n        \"messages\": [\n          \"declare_subscriber\"\n        ],\n        \"flows\": [\n          \"egress\"\n\
    \        ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/*/rgbd\",\n        \
    \  \"liftnav/v1/*/pose\",\n          \"liftnav/v1/*/pose/corrections\"\n        ]\n      },\n      {\n        \"id\":\
    \ \"player-ingress-declare_queryable-reply\",\n        \"messages\": [\n          \"declare_queryable\",\n          \"\
    reply\"\n        ],\n        \"flows\": [\n          \"ingress\"\n        ],\n        \"permission\": \"allow\",\n   \
    \     \"key_exprs\": [\n          \"liftnav/v1/@status/player/*\"\n        ]\n      },\n      {\n        \"id\": \"player-egress-query\"\
    ,\n        \"messages\": [\n          \"query\"\n        ],\n        \"flows\": [\n          \"egress\"\n        ],\n\
    \        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/@status/player/*\"\n        ]\n\
    \      },\n      {\n        \"id\": \"player-ingress-liveliness_token\",\n        \"messages\": [\n          \"liveliness_token\"\
    \n        ],\n        \"flows\": [\n          \"ingress\"\n        ],\n        \"permission\": \"allow\",\n        \"\
    key_exprs\": [\n          \"liftnav/v1/@alive/player/*\"\n        ]\n      },\n      {\n        \"id\": \"player-ingress-liveliness_query\"\
    ,\n        \"messages\": [\n          \"liveliness_query\"\n        ],\n        \"flows\": [\n          \"ingress\"\n\
    \        ],\n        \"permission\": \"allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/@alive/player/*\"\n\
    \        ]\n      },\n      {\n        \"id\": \"player-egress-liveliness_token\",\n        \"messages\": [\n        \
    \  \"liveliness_token\"\n        ],\n        \"flows\": [\n          \"egress\"\n        ],\n        \"permission\": \"\
    allow\",\n        \"key_exprs\": [\n          \"liftnav/v1/@alive/player/*\"\n        ]\n      }\n    ],\n    \"subjects\"\
    : [\n      {\n        \"id\": \"mapper\",\n        \"cert_common_names\": [\n          \"mapper\"\n        ]\n      },\n\
    \      {\n        \"id\": \"detector\",\n        \"cert_common_names\": [\n          \"detector\"\n        ]\n      },\n\
    \      {\n        \"id\": \"lifter\",\n        \"cert_common_names\": [\n          \"lifter\"\n        ]\n      },\n \
    \     {\n        \"id\": \"planner\",\n        \"cert_common_names\": [\n          \"planner\"\n        ]\n      },\n\
    \      {\n        \"id\": \"navigator\",\n        \"cert_common_names\": [\n          \"navigator\"\n        ]\n     \
    \ },\n      {\n        \"id\": \"gateway\",\n        \"cert_common_names\": [\n          \"gateway\"\n        ]\n    \
    \  },\n      {\n        \"id\": \"ros2bridge\",\n        \"cert_common_names\": [\n          \"ros2bridge\"\n        ]\n\
    \      },\n      {\n        \"id\": \"splatter\",\n        \"cert_common_names\": [\n          \"splatter\"\n        ]\n\
    \      },\n      {\n        \"id\": \"player\",\n        \"cert_common_names\": [\n          \"player\"\n        ]\n \
    \     }\n    ],\n    \"policies\": [\n      {\n        \"id\": \"mapper\",\n        \"rules\": [\n          \"mapper-ingress-put\"\
    ,\n          \"mapper-egress-declare_subscriber\",\n          \"mapper-ingress-declare_subscriber\",\n          \"mapper-egress-put\"\
    ,\n          \"mapper-ingress-declare_queryable-reply\",\n          \"mapper-egress-query\",\n          \"mapper-ingress-liveliness_token\"\
    ,\n          \"mapper-ingress-liveliness_query\",\n          \"mapper-egress-liveliness_token\"\n        ],\n        \"\
    subjects\": [\n          \"mapper\"\n        ]\n      },\n      {\n        \"id\": \"detector\",\n        \"rules\": [\n\
    \          \"detector-ingress-put\",\n          \"detector-egress-declare_subscriber\",\n          \"detector-ingress-declare_subscriber\"\
    ,\n          \"detector-egress-put\",\n          \"detector-ingress-declare_queryable-reply\",\n          \"detector-egress-query\"\
    ,\n          \"detector-ingress-liveliness_token\",\n          \"detector-ingress-liveliness_query\",\n          \"detector-egress-liveliness_token\"\
    \n        ],\n        \"subjects\": [\n          \"detector\"\n        ]\n      },\n      {\n        \"id\": \"lifter\"\
    ,\n        \"rules\": [\n          \"lifter-ingress-put\",\n          \"lifter-egress-declare_subscriber\",\n        \
    \  \"lifter-ingress-declare_subscriber\",\n          \"lifter-egress-put\",\n          \"lifter-ingress-declare_queryable-reply\"\
    ,\n          \"lifter-egress-query\",\n          \"lifter-ingress-liveliness_token\",\n          \"lifter-ingress-liveliness_query\"\
    ,\n          \"lifter-egress-liveliness_token\"\n        ],\n        \"subjects\": [\n          \"lifter\"\n        ]\n\
    \      },\n      {\n        \"id\": \"planner\",\n        \"rules\": [\n          \"planner-ingress-declare_subscriber\"\
    ,\n          \"planner-egress-put\",\n          \"planner-ingress-declare_queryable-reply\",\n          \"planner-egress-query\"\
    ,\n          \"planner-ingress-query\",\n          \"planner-egress-declare_queryable-reply\",\n          \"planner-ingress-liveliness_token\"\
    ,\n          \"planner-ingress-liveliness_query\",\n          \"planner-egress-liveliness_token\"\n        ],\n      \
    \  \"subjects\": [\n          \"planner\"\n        ]\n      },\n      {\n        \"id\": \"navigator\",\n        \"rules\"\
    : [\n          \"navigator-ingress-put\",\n          \"navigator-egress-declare_subscriber\",\n          \"navigator-ingress-declare_subscriber\"\
    ,\n          \"navigator-egress-put\",\n          \"navigator-ingress-declare_queryable-reply\",\n          \"navigator-egress-query\"\
    ,\n          \"navigator-ingress-query\",\n          \"navigator-egress-declare_queryable-reply\",\n          \"navigator-ingress-liveliness_token\"\
    ,\n          \"navigator-ingress-liveliness_query\",\n          \"navigator-egress-liveliness_token\"\n        ],\n  \
    \      \"subjects\": [\n          \"navigator\"\n        ]\n      },\n      {\n        \"id\": \"gateway\",\n        \"\
    rules\": [\n          \"gateway-ingress-declare_subscriber\",\n          \"gateway-egress-put\",\n          \"gateway-ingress-declare_queryable-reply\"\
    ,\n          \"gateway-egress-query\",\n          \"gateway-ingress-query\",\n          \"gateway-egress-declare_queryable-reply\"\
    ,\n          \"gateway-ingress-liveliness_token\",\n          \"gateway-ingress-liveliness_query\",\n          \"gateway-egress-liveliness_token\"\
    \n        ],\n        \"subjects\": [\n          \"gateway\"\n        ]\n      },\n      {\n        \"id\": \"ros2bridge\"\
    ,\n        \"rules\": [\n          \"ros2bridge-ingress-put\",\n          \"ros2bridge-egress-declare_subscriber\",\n\
    \          \"ros2bridge-ingress-declare_subscriber\",\n          \"ros2bridge-egress-put\",\n          \"ros2bridge-ingress-declare_queryable-reply\"\
    ,\n          \"ros2bridge-egress-query\",\n          \"ros2bridge-ingress-query\",\n          \"ros2bridge-egress-declare_queryable-reply\"\
    ,\n          \"ros2bridge-ingress-liveliness_token\",\n          \"ros2bridge-ingress-liveliness_query\",\n          \"\
    ros2bridge-egress-liveliness_token\"\n        ],\n        \"subjects\": [\n          \"ros2bridge\"\n        ]\n     \
    \ },\n      {\n        \"id\": \"splatter\",\n        \"rules\": [\n          \"splatter-ingress-declare_subscriber\"\
    ,\n          \"splatter-egress-put\",\n          \"splatter-ingress-declare_queryable-reply\",\n          \"splatter-egress-query\"\
    ,\n          \"splatter-ingress-liveliness_token\",\n          \"splatter-ingress-liveliness_query\",\n          \"splatter-egress-liveliness_token\"\
    \n        ],\n        \"subjects\": [\n          \"splatter\"\n        ]\n      },\n      {\n        \"id\": \"player\"\
    ,\n        \"rules\": [\n          \"player-ingress-put\",\n          \"player-egress-declare_subscriber\",\n        \
    \  \"player-ingress-declare_queryable-reply\",\n          \"player-egress-query\",\n          \"player-ingress-liveliness_token\"\
    ,\n          \"player-ingress-liveliness_query\",\n          \"player-egress-liveliness_token\"\n        ],\n        \"\
    subjects\": [\n          \"player\"\n        ]\n      }\n    ]\n  }\n}\n"
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: zenohd
  labels: &id001
    app.kubernetes.io/name: zenohd
    app.kubernetes.io/part-of: liftnav
spec:
  replicas: 1
  selector:
    matchLabels: *id001
  template:
    metadata:
      labels: *id001
    spec:
      containers:
      - name: zenohd
        image: eclipse/zenoh:1.10.2
        args:
        - --config
        - /etc/zenoh/router.json5
        ports:
        - name: zenoh
          containerPort: 7447
        volumeMounts:
        - name: config
          mountPath: /etc/zenoh/router.json5
          subPath: router.json5
        - name: certs
          mountPath: /etc/zenoh/certs
          readOnly: true
        resources:
          requests:
            cpu: 250m
            memory: 256Mi
      volumes:
      - name: config
        configMap:
          name: liftnav-zenohd-config
      - name: certs
        secret:
          secretName: liftnav-zenoh-certs
          items:
          - key: ca.pem
            path: ca.pem
          - key: router.pem
            path: router.pem
          - key: router-key.pem
            path: router-key.pem
---
apiVersion: v1
kind: Service
metadata:
  name: zenohd
  labels: &id001
    app.kubernetes.io/name: zenohd
    app.kubernetes.io/part-of: liftnav
spec:
  selector: *id001
  ports:
  - name: zenoh
    port: 7447
    targetPort: 7447
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: mapper-robot1
  labels: &id001
    app.kubernetes.io/name: mapper
    app.kubernetes.io/part-of: liftnav
    liftnav/robot: robot1
spec:
  replicas: 1
  selector:
    matchLabels: *id001
  template:
    metadata:
      labels: *id001
    spec:
      containers:
      - name: mapper
        image: liftnav/mapper:latest
        env:
        - name: MAPPER_ZENOH__MODE
          value: client
        - name: MAPPER_ZENOH__CONNECT
          value: '["tls/zenohd:7447"]'
        - name: MAPPER_ZENOH__TLS_ROOT_CA_CERTIFICATE
          value: /certs/ca.pem
        - name: MAPPER_ZENOH__TLS_CERTIFICATE
          value: /certs/mapper.pem
        - name: MAPPER_ZENOH__TLS_PRIVATE_KEY
          value: /certs/mapper-key.pem
        - name: MAPPER_ROBOT_ID
          value: robot1
        - name: MAPPER_SNAPSHOT_DIR
          value: /data/mapper-robot1
        - name: MAPPER_DEVICE
          value: CUDA:0
        envFrom:
        - configMapRef:
            name: liftnav-mapper-settings
            optional: true
        volumeMounts:
        - name: certs
          mountPath: /certs
          readOnly: true
        - name: state
          mountPath: /data
        resources:
          requests:
            cpu: '1'
            memory: 4Gi
          limits:
            nvidia.com/gpu: 1
        livenessProbe:
          exec:
            command:
            - python
            - -m
            - liftnav.healthcheck
            - mapper
          initialDelaySeconds: 30
          periodSeconds: 15
          timeoutSeconds: 5
        securityContext:
          runAsNonRoot: true
          runAsUser: 10001
          allowPrivilegeEscalation: false
      volumes:
      - name: certs
        secret:
          secretName: liftnav-zenoh-certs
          items:
          - key: ca.pem
            path: ca.pem
          - key: mapper.pem
            path: mapper.pem
          - key: mapper-key.pem
            path: mapper-key.pem
      - name: state
        persistentVolumeClaim:
          claimName: mapper-robot1-state
      securityContext:
        fsGroup: 10001
      nodeSelector:
        nvidia.com/gpu.present: 'true'
      tolerations:
      - key: nvidia.com/gpu
        operator: Exists
        effect: NoSchedule
---
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: mapper-robot1-state
  labels:
    app.kubernetes.io/name: mapper
    app.kubernetes.io/part-of: liftnav
    liftnav/robot: robot1
spec:
  accessModes:
  - ReadWriteOnce
  resources:
    requests:
      storage: 5Gi
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: mapper-robot2
  labels: &id001
    app.kubernetes.io/name: mapper
    app.kubernetes.io/part-of: liftnav
    liftnav/robot: robot2
spec:
  replicas: 1
  selector:
    matchLabels: *id001
  template:
    metadata:
      labels: *id001
    spec:
      containers:
      - name: mapper
        image: liftnav/mapper:latest
        env:
        - name: MAPPER_ZENOH__MODE
          value: client
        - name: MAPPER_ZENOH__CONNECT
          value: '["tls/zenohd:7447"]'
        - name: MAPPER_ZENOH__TLS_ROOT_CA_CERTIFICATE
          value: /certs/ca.pem
        - name: MAPPER_ZENOH__TLS_CERTIFICATE
          value: /certs/mapper.pem
        - name: MAPPER_ZENOH__TLS_PRIVATE_KEY
          value: /certs/mapper-key.pem
        - name: MAPPER_ROBOT_ID
          value: robot2
        - name: MAPPER_SNAPSHOT_DIR
          value: /data/mapper-robot2
        - name: MAPPER_DEVICE
          value: CUDA:0
        envFrom:
        - configMapRef:
            name: liftnav-mapper-settings
            optional: true
        volumeMounts:
        - name: certs
          mountPath: /certs
          readOnly: true
        - name: state
          mountPath: /data
        resources:
          requests:
            cpu: '1'
            memory: 4Gi
          limits:
            nvidia.com/gpu: 1
        livenessProbe:
          exec:
            command:
            - python
            - -m
            - liftnav.healthcheck
            - mapper
          initialDelaySeconds: 30
          periodSeconds: 15
          timeoutSeconds: 5
        securityContext:
          runAsNonRoot: true
          runAsUser: 10001
          allowPrivilegeEscalation: false
      volumes:
      - name: certs
        secret:
          secretName: liftnav-zenoh-certs
          items:
          - key: ca.pem
            path: ca.pem
          - key: mapper.pem
            path: mapper.pem
          - key: mapper-key.pem
            path: mapper-key.pem
      - name: state
        persistentVolumeClaim:
          claimName: mapper-robot2-state
      securityContext:
        fsGroup: 10001
      nodeSelector:
        nvidia.com/gpu.present: 'true'
      tolerations:
      - key: nvidia.com/gpu
        operator: Exists
        effect: NoSchedule
---
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: mapper-robot2-state
  labels:
    app.kubernetes.io/name: mapper
    app.kubernetes.io/part-of: liftnav
    liftnav/robot: robot2
spec:
  accessModes:
  - ReadWriteOnce
  resources:
    requests:
      storage: 5Gi
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: detector
  labels: &id001
    app.kubernetes.io/name: detector
    app.kubernetes.io/part-of: liftnav
spec:
  replicas: 1
  selector:
    matchLabels: *id001
  template:
    metadata:
      labels: *id001
    spec:
      containers:
      - name: detector
        image: liftnav/detector:latest
        env:
        - name: DETECTOR_ZENOH__MODE
          value: client
        - name: DETECTOR_ZENOH__CONNECT
          value: '["tls/zenohd:7447"]'
        - name: DETECTOR_ZENOH__TLS_ROOT_CA_CERTIFICATE
          value: /certs/ca.pem
        - name: DETECTOR_ZENOH__TLS_CERTIFICATE
          value: /certs/detector.pem
        - name: DETECTOR_ZENOH__TLS_PRIVATE_KEY
          value: /certs/detector-key.pem
        envFrom:
        - configMapRef:
            name: liftnav-detector-settings
            optional: true
        volumeMounts:
        - name: certs
          mountPath: /certs
          readOnly: true
        resources:
          requests:
            cpu: '1'
            memory: 4Gi
          limits:
            nvidia.com/gpu: 1
        livenessProbe:
          exec:
            command:
            - python
            - -m
            - liftnav.healthcheck
            - detector
          initialDelaySeconds: 30
          periodSeconds: 15
          timeoutSeconds: 5
        securityContext:
          runAsNonRoot: true
          runAsUser: 10001
          allowPrivilegeEscalation: false
      volumes:
      - name: certs
        secret:
          secretName: liftnav-zenoh-certs
          items:
          - key: ca.pem
            path: ca.pem
          - key: detector.pem
            path: detector.pem
          - key: detector-key.pem
            path: detector-key.pem
      securityContext:
        fsGroup: 10001
      nodeSelector:
        nvidia.com/gpu.present: 'true'
      tolerations:
      - key: nvidia.com/gpu
        operator: Exists
        effect: NoSchedule
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: lifter-robot1
  labels: &id001
    app.kubernetes.io/name: lifter
    app.kubernetes.io/part-of: liftnav
    liftnav/robot: robot1
spec:
  replicas: 1
  selector:
    matchLabels: *id001
  template:
    metadata:
      labels: *id001
    spec:
      containers:
      - name: lifter
        image: liftnav/lifter:latest
        env:
        - name: LIFTER_ZENOH__MODE
          value: client
        - name: LIFTER_ZENOH__CONNECT
          value: '["tls/zenohd:7447"]'
        - name: LIFTER_ZENOH__TLS_ROOT_CA_CERTIFICATE
          value: /certs/ca.pem
        - name: LIFTER_ZENOH__TLS_CERTIFICATE
          value: /certs/lifter.pem
        - name: LIFTER_ZENOH__TLS_PRIVATE_KEY
          value: /certs/lifter-key.pem
        - name: LIFTER_ROBOT_ID
          value: robot1
        - name: LIFTER_REGISTRY_PATH
          value: /data/registry-robot1.sqlite
        envFrom:
        - configMapRef:
            name: liftnav-lifter-settings
            optional: true
        volumeMounts:
        - name: certs
          mountPath: /certs
          readOnly: true
        - name: state
          mountPath: /data
        resources:
          requests:
            cpu: 500m
            memory: 1Gi
        livenessProbe:
          exec:
            command:
            - python
            - -m
            - liftnav.healthcheck
            - lifter
          initialDelaySeconds: 30
          periodSeconds: 15
          timeoutSeconds: 5
        securityContext:
          runAsNonRoot: true
          runAsUser: 10001
          allowPrivilegeEscalation: false
      volumes:
      - name: certs
        secret:
          secretName: liftnav-zenoh-certs
          items:
          - key: ca.pem
            path: ca.pem
          - key: lifter.pem
            path: lifter.pem
          - key: lifter-key.pem
            path: lifter-key.pem
      - name: state
        persistentVolumeClaim:
          claimName: lifter-robot1-state
      securityContext:
        fsGroup: 10001
---
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: lifter-robot1-state
  labels:
    app.kubernetes.io/name: lifter
    app.kubernetes.io/part-of: liftnav
    liftnav/robot: robot1
spec:
  accessModes:
  - ReadWriteOnce
  resources:
    requests:
      storage: 5Gi
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: lifter-robot2
  labels: &id001
    app.kubernetes.io/name: lifter
    app.kubernetes.io/part-of: liftnav
    liftnav/robot: robot2
spec:
  replicas: 1
  selector:
    matchLabels: *id001
  template:
    metadata:
      labels: *id001
    spec:
      containers:
      - name: lifter
        image: liftnav/lifter:latest
        env:
        - name: LIFTER_ZENOH__MODE
          value: client
        - name: LIFTER_ZENOH__CONNECT
          value: '["tls/zenohd:7447"]'
        - name: LIFTER_ZENOH__TLS_ROOT_CA_CERTIFICATE
          value: /certs/ca.pem
        - name: LIFTER_ZENOH__TLS_CERTIFICATE
          value: /certs/lifter.pem
        - name: LIFTER_ZENOH__TLS_PRIVATE_KEY
          value: /certs/lifter-key.pem
        - name: LIFTER_ROBOT_ID
          value: robot2
        - name: LIFTER_REGISTRY_PATH
          value: /data/registry-robot2.sqlite
        envFrom:
        - configMapRef:
            name: liftnav-lifter-settings
            optional: true
        volumeMounts:
        - name: certs
          mountPath: /certs
          readOnly: true
        - name: state
          mountPath: /data
        resources:
          requests:
            cpu: 500m
            memory: 1Gi
        livenessProbe:
          exec:
            command:
            - python
            - -m
            - liftnav.healthcheck
            - lifter
          initialDelaySeconds: 30
          periodSeconds: 15
          timeoutSeconds: 5
        securityContext:
          runAsNonRoot: true
          runAsUser: 10001
          allowPrivilegeEscalation: false
      volumes:
      - name: certs
        secret:
          secretName: liftnav-zenoh-certs
          items:
          - key: ca.pem
            path: ca.pem
          - key: lifter.pem
            path: lifter.pem
          - key: lifter-key.pem
            path: lifter-key.pem
      - name: state
        persistentVolumeClaim:
          claimName: lifter-robot2-state
      securityContext:
        fsGroup: 10001
---
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: lifter-robot2-state
  labels:
    app.kubernetes.io/name: lifter
    app.kubernetes.io/part-of: liftnav
    liftnav/robot: robot2
spec:
  accessModes:
  - ReadWriteOnce
  resources:
    requests:
      storage: 5Gi
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: planner
  labels: &id001
    app.kubernetes.io/name: planner
    app.kubernetes.io/part-of: liftnav
spec:
  replicas: 1
  selector:
    matchLabels: *id001
  template:
    metadata:
      labels: *id001
    spec:
      containers:
      - name: planner
        image: liftnav/planner:latest
        env:
        - name: PLANNER_ZENOH__MODE
          value: client
        - name: PLANNER_ZENOH__CONNECT
          value: '["tls/zenohd:7447"]'
        - name: PLANNER_ZENOH__TLS_ROOT_CA_CERTIFICATE
          value: /certs/ca.pem
        - name: PLANNER_ZENOH__TLS_CERTIFICATE
          value: /certs/planner.pem
        - name: PLANNER_ZENOH__TLS_PRIVATE_KEY
          value: /certs/planner-key.pem
        envFrom:
        - configMapRef:
            name: liftnav-planner-settings
            optional: true
        volumeMounts:
        - name: certs
          mountPath: /certs
          readOnly: true
        resources:
          requests:
            cpu: 500m
            memory: 1Gi
        livenessProbe:
          exec:
            command:
            - python
            - -m
            - liftnav.healthcheck
            - planner
          initialDelaySeconds: 30
          periodSeconds: 15
          timeoutSeconds: 5
        securityContext:
          runAsNonRoot: true
          runAsUser: 10001
          allowPrivilegeEscalation: false
      volumes:
      - name: certs
        secret:
          secretName: liftnav-zenoh-certs
          items:
          - key: ca.pem
            path: ca.pem
          - key: planner.pem
            path: planner.pem
          - key: planner-key.pem
            path: planner-key.pem
      securityContext:
        fsGroup: 10001
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: navigator
  labels: &id001
    app.kubernetes.io/name: navigator
    app.kubernetes.io/part-of: liftnav
spec:
  replicas: 1
  selector:
    matchLabels: *id001
  template:
    metadata:
      labels: *id001
    spec:
      containers:
      - name: navigator
        image: liftnav/navigator:latest
        env:
        - name: NAVIGATOR_ZENOH__MODE
          value: client
        - name: NAVIGATOR_ZENOH__CONNECT
          value: '["tls/zenohd:7447"]'
        - name: NAVIGATOR_ZENOH__TLS_ROOT_CA_CERTIFICATE
          value: /certs/ca.pem
        - name: NAVIGATOR_ZENOH__TLS_CERTIFICATE
          value: /certs/navigator.pem
        - name: NAVIGATOR_ZENOH__TLS_PRIVATE_KEY
          value: /certs/navigator-key.pem
        - name: NAVIGATOR_GOALS_PATH
          value: /data/goals.sqlite
        envFrom:
        - configMapRef:
            name: liftnav-navigator-settings
            optional: true
        volumeMounts:
        - name: certs
          mountPath: /certs
          readOnly: true
        - name: state
          mountPath: /data
        resources:
          requests:
            cpu: 500m
            memory: 1Gi
        livenessProbe:
          exec:
            command:
            - python
            - -m
            - liftnav.healthcheck
            - navigator
          initialDelaySeconds: 30
          periodSeconds: 15
          timeoutSeconds: 5
        securityContext:
          runAsNonRoot: true
          runAsUser: 10001
          allowPrivilegeEscalation: false
      volumes:
      - name: certs
        secret:
          secretName: liftnav-zenoh-certs
          items:
          - key: ca.pem
            path: ca.pem
          - key: navigator.pem
            path: navigator.pem
          - key: navigator-key.pem
            path: navigator-key.pem
      - name: state
        persistentVolumeClaim:
          claimName: navigator-state
      securityContext:
        fsGroup: 10001
---
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: navigator-state
  labels:
    app.kubernetes.io/name: navigator
    app.kubernetes.io/part-of: liftnav
spec:
  accessModes:
  - ReadWriteOnce
  resources:
    requests:
      storage: 5Gi
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: gateway
  labels: &id001
    app.kubernetes.io/name: gateway
    app.kubernetes.io/part-of: liftnav
spec:
  replicas: 1
  selector:
    matchLabels: *id001
  template:
    metadata:
      labels: *id001
    spec:
      containers:
      - name: gateway
        image: liftnav/gateway:latest
        env:
        - name: GATEWAY_ZENOH__MODE
          value: client
        - name: GATEWAY_ZENOH__CONNECT
          value: '["tls/zenohd:7447"]'
        - name: GATEWAY_ZENOH__TLS_ROOT_CA_CERTIFICATE
          value: /certs/ca.pem
        - name: GATEWAY_ZENOH__TLS_CERTIFICATE
          value: /certs/gateway.pem
        - name: GATEWAY_ZENOH__TLS_PRIVATE_KEY
          value: /certs/gateway-key.pem
        - name: GATEWAY_HOST
          value: 0.0.0.0
        - name: GATEWAY_TOKENS_FILE
          value: /run/secrets/gateway/tokens.json
        envFrom:
        - configMapRef:
            name: liftnav-gateway-settings
            optional: true
        volumeMounts:
        - name: certs
          mountPath: /certs
          readOnly: true
        - name: tokens
          mountPath: /run/secrets/gateway
          readOnly: true
        resources:
          requests:
            cpu: 500m
            memory: 1Gi
        livenessProbe:
          exec:
            command:
            - python
            - -m
            - liftnav.healthcheck
            - gateway
          initialDelaySeconds: 30
          periodSeconds: 15
          timeoutSeconds: 5
        securityContext:
          runAsNonRoot: true
          runAsUser: 10001
          allowPrivilegeEscalation: false
        ports:
        - name: http
          containerPort: 8000
        readinessProbe:
          httpGet:
            path: /healthz
            port: 8000
          periodSeconds: 10
      volumes:
      - name: certs
        secret:
          secretName: liftnav-zenoh-certs
          items:
          - key: ca.pem
            path: ca.pem
          - key: gateway.pem
            path: gateway.pem
          - key: gateway-key.pem
            path: gateway-key.pem
      - name: tokens
        secret:
          secretName: liftnav-gateway-tokens
      securityContext:
        fsGroup: 10001
---
apiVersion: v1
kind: Service
metadata:
  name: gateway
  labels: &id001
    app.kubernetes.io/name: gateway
    app.kubernetes.io/part-of: liftnav
spec:
  selector: *id001
  ports:
  - name: http
    port: 8000
    targetPort: 8000
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: ros2bridge-robot1
  labels: &id001
    app.kubernetes.io/name: ros2bridge
    app.kubernetes.io/part-of: liftnav
    liftnav/robot: robot1
spec:
  replicas: 0
  selector:
    matchLabels: *id001
  template:
    metadata:
      labels: *id001
    spec:
      containers:
      - name: ros2bridge
        image: liftnav/ros2bridge:latest
        env:
        - name: ROS2BRIDGE_ZENOH__MODE
          value: client
        - name: ROS2BRIDGE_ZENOH__CONNECT
          value: '["tls/zenohd:7447"]'
        - name: ROS2BRIDGE_ZENOH__TLS_ROOT_CA_CERTIFICATE
          value: /certs/ca.pem
        - name: ROS2BRIDGE_ZENOH__TLS_CERTIFICATE
          value: /certs/ros2bridge.pem
        - name: ROS2BRIDGE_ZENOH__TLS_PRIVATE_KEY
          value: /certs/ros2bridge-key.pem
        - name: ROS2BRIDGE_ROBOT_ID
          value: robot1
        envFrom:
        - configMapRef:
            name: liftnav-ros2bridge-settings
            optional: true
        volumeMounts:
        - name: certs
          mountPath: /certs
          readOnly: true
        resources:
          requests:
            cpu: 500m
            memory: 1Gi
        livenessProbe:
          exec:
            command:
            - python
            - -m
            - liftnav.healthcheck
            - ros2bridge
          initialDelaySeconds: 30
          periodSeconds: 15
          timeoutSeconds: 5
        securityContext:
          runAsNonRoot: true
          runAsUser: 10001
          allowPrivilegeEscalation: false
      volumes:
      - name: certs
        secret:
          secretName: liftnav-zenoh-certs
          items:
          - key: ca.pem
            path: ca.pem
          - key: ros2bridge.pem
            path: ros2bridge.pem
          - key: ros2bridge-key.pem
            path: ros2bridge-key.pem
      securityContext:
        fsGroup: 10001
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: ros2bridge-robot2
  labels: &id001
    app.kubernetes.io/name: ros2bridge
    app.kubernetes.io/part-of: liftnav
    liftnav/robot: robot2
spec:
  replicas: 0
  selector:
    matchLabels: *id001
  template:
    metadata:
      labels: *id001
    spec:
      containers:
      - name: ros2bridge
        image: liftnav/ros2bridge:latest
        env:
        - name: ROS2BRIDGE_ZENOH__MODE
          value: client
        - name: ROS2BRIDGE_ZENOH__CONNECT
          value: '["tls/zenohd:7447"]'
        - name: ROS2BRIDGE_ZENOH__TLS_ROOT_CA_CERTIFICATE
          value: /certs/ca.pem
        - name: ROS2BRIDGE_ZENOH__TLS_CERTIFICATE
          value: /certs/ros2bridge.pem
        - name: ROS2BRIDGE_ZENOH__TLS_PRIVATE_KEY
          value: /certs/ros2bridge-key.pem
        - name: ROS2BRIDGE_ROBOT_ID
          value: robot2
        envFrom:
        - configMapRef:
            name: liftnav-ros2bridge-settings
            optional: true
        volumeMounts:
        - name: certs
          mountPath: /certs
          readOnly: true
        resources:
          requests:
            cpu: 500m
            memory: 1Gi
        livenessProbe:
          exec:
            command:
            - python
            - -m
            - liftnav.healthcheck
            - ros2bridge
          initialDelaySeconds: 30
          periodSeconds: 15
          timeoutSeconds: 5
        securityContext:
          runAsNonRoot: true
          runAsUser: 10001
          allowPrivilegeEscalation: false
      volumes:
      - name: certs
        secret:
          secretName: liftnav-zenoh-certs
          items:
          - key: ca.pem
            path: ca.pem
          - key: ros2bridge.pem
            path: ros2bridge.pem
          - key: ros2bridge-key.pem
            path: ros2bridge-key.pem
      securityContext:
        fsGroup: 10001
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: splatter-robot1
  labels: &id001
    app.kubernetes.io/name: splatter
    app.kubernetes.io/part-of: liftnav
    liftnav/robot: robot1
spec:
  replicas: 0
  selector:
    matchLabels: *id001
  template:
    metadata:
      labels: *id001
    spec:
      containers:
      - name: splatter
        image: liftnav/splatter:latest
        env:
        - name: SPLATTER_ZENOH__MODE
          value: client
        - name: SPLATTER_ZENOH__CONNECT
          value: '["tls/zenohd:7447"]'
        - name: SPLATTER_ZENOH__TLS_ROOT_CA_CERTIFICATE
          value: /certs/ca.pem
        - name: SPLATTER_ZENOH__TLS_CERTIFICATE
          value: /certs/splatter.pem
        - name: SPLATTER_ZENOH__TLS_PRIVATE_KEY
          value: /certs/splatter-key.pem
        - name: SPLATTER_ROBOT_ID
          value: robot1
        - name: SPLATTER_SNAPSHOT_PATH
          value: /data/splat-robot1.ply
        envFrom:
        - configMapRef:
            name: liftnav-splatter-settings
            optional: true
        volumeMounts:
        - name: certs
          mountPath: /certs
          readOnly: true
        - name: state
          mountPath: /data
        resources:
          requests:
            cpu: '1'
            memory: 4Gi
          limits:
            nvidia.com/gpu: 1
        livenessProbe:
          exec:
            command:
            - python
            - -m
            - liftnav.healthcheck
            - splatter
          initialDelaySeconds: 30
          periodSeconds: 15
          timeoutSeconds: 5
        securityContext:
          runAsNonRoot: true
          runAsUser: 10001
          allowPrivilegeEscalation: false
      volumes:
      - name: certs
        secret:
          secretName: liftnav-zenoh-certs
          items:
          - key: ca.pem
            path: ca.pem
          - key: splatter.pem
            path: splatter.pem
          - key: splatter-key.pem
            path: splatter-key.pem
      - name: state
        persistentVolumeClaim:
          claimName: splatter-robot1-state
      securityContext:
        fsGroup: 10001
      nodeSelector:
        nvidia.com/gpu.present: 'true'
      tolerations:
      - key: nvidia.com/gpu
        operator: Exists
        effect: NoSchedule
---
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: splatter-robot1-state
  labels:
    app.kubernetes.io/name: splatter
    app.kubernetes.io/part-of: liftnav
    liftnav/robot: robot1
spec:
  accessModes:
  - ReadWriteOnce
  resources:
    requests:
      storage: 5Gi
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: splatter-robot2
  labels: &id001
    app.kubernetes.io/name: splatter
    app.kubernetes.io/part-of: liftnav
    liftnav/robot: robot2
spec:
  replicas: 0
  selector:
    matchLabels: *id001
  template:
    metadata:
      labels: *id001
    spec:
      containers:
      - name: splatter
        image: liftnav/splatter:latest
        env:
        - name: SPLATTER_ZENOH__MODE
          value: client
        - name: SPLATTER_ZENOH__CONNECT
          value: '["tls/zenohd:7447"]'
        - name: SPLATTER_ZENOH__TLS_ROOT_CA_CERTIFICATE
          value: /certs/ca.pem
        - name: SPLATTER_ZENOH__TLS_CERTIFICATE
          value: /certs/splatter.pem
        - name: SPLATTER_ZENOH__TLS_PRIVATE_KEY
          value: /certs/splatter-key.pem
        - name: SPLATTER_ROBOT_ID
          value: robot2
        - name: SPLATTER_SNAPSHOT_PATH
          value: /data/splat-robot2.ply
        envFrom:
        - configMapRef:
            name: liftnav-splatter-settings
            optional: true
        volumeMounts:
        - name: certs
          mountPath: /certs
          readOnly: true
        - name: state
          mountPath: /data
        resources:
          requests:
            cpu: '1'
            memory: 4Gi
          limits:
            nvidia.com/gpu: 1
        livenessProbe:
          exec:
            command:
            - python
            - -m
            - liftnav.healthcheck
            - splatter
          initialDelaySeconds: 30
          periodSeconds: 15
          timeoutSeconds: 5
        securityContext:
          runAsNonRoot: true
          runAsUser: 10001
          allowPrivilegeEscalation: false
      volumes:
      - name: certs
        secret:
          secretName: liftnav-zenoh-certs
          items:
          - key: ca.pem
            path: ca.pem
          - key: splatter.pem
            path: splatter.pem
          - key: splatter-key.pem
            path: splatter-key.pem
      - name: state
        persistentVolumeClaim:
          claimName: splatter-robot2-state
      securityContext:
        fsGroup: 10001
      nodeSelector:
        nvidia.com/gpu.present: 'true'
      tolerations:
      - key: nvidia.com/gpu
        operator: Exists
        effect: NoSchedule
---
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: splatter-robot2-state
  labels:
    app.kubernetes.io/name: splatter
    app.kubernetes.io/part-of: liftnav
    liftnav/robot: robot2
spec:
  accessModes:
  - ReadWriteOnce
  resources:
    requests:
      storage: 5Gi
