"""Everyday words for OSM tag values, used only to write paraphrased descriptions.

This module is private to :mod:`gotpr.text.describe`. Nothing that parses or
matches descriptions may import it: the ``paraphrased`` tier measures whether
the matcher copes with words people use ("car park") for what the map says
("parking"), and a matcher that read this list would pass that test by
cheating. ``tests/test_describe.py`` enforces the isolation.

Lookups go by ``(tag_key, tag_value)`` first, because one value reads
differently under different keys (``highway=residential`` is a street,
``landuse=residential`` is houses), then by value, then by key.
"""

from __future__ import annotations

import re

#: Words for a value whatever its key. The first form is the most common one.
VALUE_WORDS: dict[str, tuple[str, ...]] = {
    # amenity: food and drink
    "cafe": ("coffee shop", "cafe", "coffee place"),
    "restaurant": ("restaurant", "place to eat"),
    "fast_food": ("burger place", "takeaway", "fast food place", "snack bar"),
    "bar": ("bar", "cocktail bar"),
    "pub": ("pub", "bar"),
    "biergarten": ("beer garden",),
    "ice_cream": ("ice cream shop", "ice cream parlour", "gelato place"),
    "food_court": ("food court",),
    # amenity: money, health, education
    "bank": ("bank",),
    "atm": ("cash machine", "ATM", "cashpoint"),
    "bureau_de_change": ("currency exchange", "exchange office"),
    "money_transfer": ("money transfer shop",),
    "pharmacy": ("chemist", "pharmacy", "drugstore"),
    "hospital": ("hospital",),
    "clinic": ("clinic", "medical centre"),
    "doctors": ("doctor's surgery", "doctor's office", "GP practice"),
    "doctor": ("doctor's surgery", "doctor's office"),
    "dentist": ("dentist", "dental practice"),
    "veterinary": ("vet", "animal clinic"),
    "physiotherapist": ("physio", "physiotherapy practice"),
    "optometrist": ("optician", "eye doctor"),
    "psychotherapist": ("therapist's practice",),
    "laboratory": ("medical lab",),
    "school": ("school",),
    "kindergarten": ("nursery", "preschool", "daycare"),
    "childcare": ("daycare", "child care centre"),
    "college": ("college",),
    "university": ("university", "uni", "campus"),
    "library": ("library",),
    "language_school": ("language school",),
    "music_school": ("music school",),
    "driving_school": ("driving school",),
    "dancing_school": ("dance school",),
    # amenity: public services
    "place_of_worship": ("church", "place of worship", "chapel"),
    "post_office": ("post office",),
    "post_box": ("post box", "mailbox", "letter box"),
    "letter_box": ("letter box", "mailbox"),
    "parcel_locker": ("parcel locker", "parcel station"),
    "police": ("police station", "cop shop"),
    "fire_station": ("fire station", "fire hall"),
    "townhall": ("town hall", "city hall"),
    "courthouse": ("courthouse", "court"),
    "community_centre": ("community centre", "community hall"),
    "social_facility": ("care home", "social services building"),
    "nursing_home": ("nursing home", "care home"),
    "social_centre": ("social club",),
    "embassy": ("embassy",),
    "prison": ("prison", "jail"),
    "animal_shelter": ("animal shelter",),
    # amenity: culture and nightlife
    "theatre": ("theatre", "playhouse"),
    "cinema": ("cinema", "movie theater", "movies"),
    "arts_centre": ("arts centre", "art centre"),
    "nightclub": ("nightclub", "club", "disco"),
    "casino": ("casino",),
    "events_venue": ("event hall", "venue"),
    "conference_centre": ("conference centre",),
    "studio": ("studio",),
    "internet_cafe": ("internet cafe",),
    # amenity: street furniture
    "toilets": ("public toilets", "toilet", "restroom"),
    "drinking_water": ("water fountain", "drinking fountain", "water tap"),
    "fountain": ("fountain",),
    "bench": ("bench", "park bench", "seat"),
    "waste_basket": ("bin", "rubbish bin", "trash can", "litter bin"),
    "recycling": ("recycling bins", "bottle bank", "recycling point"),
    "waste_disposal": ("dumpster", "skip", "big bin"),
    "vending_machine": ("vending machine",),
    "telephone": ("phone box", "payphone", "phone booth"),
    "clock": ("clock", "street clock"),
    "shelter": ("shelter",),
    "bbq": ("barbecue", "grill"),
    "public_bookcase": ("book exchange", "little library"),
    "photo_booth": ("photo booth",),
    "payment_terminal": ("ticket machine",),
    "ticket_validator": ("ticket validator",),
    "hunting_stand": ("hunting stand", "hide"),
    "water_point": ("water point",),
    "lounger": ("lounger", "deck chair"),
    "luggage_locker": ("luggage lockers",),
    "grave_yard": ("graveyard", "churchyard"),
    "marketplace": ("market", "market square"),
    # amenity: transport
    "parking": ("car park", "parking lot", "parking area", "parking place"),
    "parking_space": ("parking space", "parking spot"),
    "parking_entrance": ("car park entrance", "garage entrance"),
    "bicycle_parking": ("bike rack", "bicycle stand", "bike parking"),
    "motorcycle_parking": ("motorbike parking",),
    "bicycle_rental": ("bike rental", "bike share station", "rental bikes"),
    "kick-scooter_rental": ("scooter rental",),
    "boat_rental": ("boat hire",),
    "car_rental": ("car hire", "car rental"),
    "car_sharing": ("car share spot", "car sharing station"),
    "car_wash": ("car wash",),
    "charging_station": ("charging point", "EV charger", "charging station"),
    "fuel": ("petrol station", "gas station", "filling station"),
    "taxi": ("taxi rank", "taxi stand", "cab rank"),
    "bus_station": ("bus station", "bus depot"),
    "ferry_terminal": ("ferry terminal", "ferry dock"),
    "loading_dock": ("loading bay", "loading dock"),
    # shop
    "supermarket": ("supermarket", "grocery store", "grocer's"),
    "convenience": ("corner shop", "convenience store", "mini market"),
    "bakery": ("bakery", "baker's"),
    "butcher": ("butcher's", "butcher shop"),
    "clothes": ("clothes shop", "clothing store", "fashion store"),
    "boutique": ("boutique",),
    "fashion_accessories": ("accessories shop",),
    "shoes": ("shoe shop", "shoe store"),
    "bag": ("bag shop",),
    "hairdresser": ("hairdresser", "barber", "hair salon"),
    "beauty": ("beauty salon", "nail salon"),
    "cosmetics": ("cosmetics shop", "make-up shop"),
    "perfumery": ("perfume shop",),
    "tattoo": ("tattoo parlour", "tattoo studio"),
    "massage": ("massage parlour",),
    "florist": ("flower shop", "florist"),
    "garden_centre": ("garden centre",),
    "books": ("bookshop", "bookstore"),
    "stationery": ("stationery shop", "paper shop"),
    "newsagent": ("newsagent", "news stand"),
    "kiosk": ("kiosk", "news stand"),
    "tobacco": ("tobacconist", "tobacco shop"),
    "e-cigarette": ("vape shop",),
    "lottery": ("lottery shop",),
    "mobile_phone": ("phone shop", "mobile shop"),
    "electronics": ("electronics store",),
    "computer": ("computer shop",),
    "video_games": ("game shop",),
    "hardware": ("hardware store", "DIY shop"),
    "doityourself": ("DIY store", "hardware store"),
    "paint": ("paint shop",),
    "locksmith": ("locksmith", "key cutter"),
    "furniture": ("furniture shop", "furniture store"),
    "interior_decoration": ("home decor shop",),
    "kitchen": ("kitchen shop",),
    "bed": ("bed shop",),
    "houseware": ("homeware shop", "kitchenware shop"),
    "jewelry": ("jeweller's", "jewelry store"),
    "optician": ("optician", "glasses shop"),
    "hearing_aids": ("hearing aid shop",),
    "medical_supply": ("medical supply store",),
    "chemist": ("drugstore", "chemist"),
    "department_store": ("department store",),
    "mall": ("shopping centre", "mall", "shopping mall"),
    "variety_store": ("pound shop", "dollar store", "discount store"),
    "general": ("general store",),
    "second_hand": ("second-hand shop", "thrift store"),
    "charity": ("charity shop", "thrift shop"),
    "antiques": ("antique shop",),
    "alcohol": ("liquor store", "off-licence", "bottle shop"),
    "beverages": ("drinks shop", "drinks market"),
    "wine": ("wine shop", "wine merchant"),
    "greengrocer": ("greengrocer", "fruit and veg shop"),
    "deli": ("deli", "delicatessen"),
    "confectionery": ("sweet shop", "candy store"),
    "chocolate": ("chocolate shop",),
    "pastry": ("cake shop", "patisserie"),
    "seafood": ("fish shop", "fishmonger"),
    "cheese": ("cheese shop",),
    "coffee": ("coffee roaster", "coffee shop"),
    "tea": ("tea shop",),
    "farm": ("farm shop", "farm"),
    "nutrition_supplements": ("health food shop",),
    "toys": ("toy shop", "toy store"),
    "sports": ("sports shop", "sporting goods store"),
    "outdoor": ("outdoor shop", "camping shop"),
    "bicycle": ("bike shop", "cycle shop"),
    "car": ("car dealer", "car showroom"),
    "car_repair": ("garage", "car repair shop", "mechanic"),
    "car_parts": ("car parts shop",),
    "tyres": ("tyre shop", "tire shop"),
    "motorcycle": ("motorbike shop",),
    "gift": ("gift shop", "souvenir shop"),
    "art": ("art shop", "gallery"),
    "craft": ("craft shop",),
    "frame": ("framing shop",),
    "fabric": ("fabric shop",),
    "music": ("record shop", "music shop"),
    "musical_instrument": ("music shop", "instrument shop"),
    "photo": ("photo shop", "camera shop"),
    "copyshop": ("copy shop", "print shop"),
    "ticket": ("ticket office",),
    "laundry": ("laundrette", "laundromat"),
    "dry_cleaning": ("dry cleaner's", "dry cleaner"),
    "travel_agency": ("travel agent", "travel agency"),
    "pet": ("pet shop", "pet store"),
    "funeral_directors": ("funeral home", "undertaker's"),
    "storage_rental": ("self storage",),
    "vacant": ("empty shop", "vacant shop"),
    # tourism
    "hotel": ("hotel",),
    "hostel": ("hostel", "youth hostel"),
    "guest_house": ("guest house", "B&B", "bed and breakfast"),
    "motel": ("motel",),
    "apartment": ("holiday flat", "holiday apartment"),
    "museum": ("museum",),
    "gallery": ("art gallery", "gallery"),
    "attraction": ("tourist attraction", "sight"),
    "viewpoint": ("lookout", "viewpoint", "scenic spot"),
    "artwork": ("sculpture", "statue", "piece of public art", "mural"),
    "information": ("information board", "map board", "tourist info"),
    "picnic_site": ("picnic area", "picnic spot"),
    "camp_site": ("campsite", "camping ground"),
    "zoo": ("zoo",),
    "theme_park": ("amusement park", "theme park"),
    # leisure
    "park": ("park", "green", "public garden"),
    "playground": ("playground", "play area", "kids' playground"),
    "pitch": ("sports field", "football pitch", "playing field", "court"),
    "sports_centre": ("sports centre", "leisure centre"),
    "sports_hall": ("sports hall", "gym hall"),
    "fitness_centre": ("gym", "fitness studio", "health club"),
    "fitness_station": ("outdoor gym", "exercise station"),
    "swimming_pool": ("swimming pool", "pool"),
    "water_park": ("water park",),
    "sauna": ("sauna",),
    "garden": ("garden", "little garden", "flower garden"),
    "stadium": ("stadium", "arena"),
    "track": ("running track",),
    "dog_park": ("dog park", "dog run"),
    "marina": ("marina", "harbour"),
    "golf_course": ("golf course",),
    "miniature_golf": ("mini golf", "crazy golf"),
    "ice_rink": ("ice rink", "skating rink"),
    "nature_reserve": ("nature reserve",),
    "common": ("common", "green"),
    "outdoor_seating": ("outdoor seating", "terrace", "patio"),
    "picnic_table": ("picnic table",),
    "bandstand": ("bandstand",),
    "slipway": ("boat ramp", "slipway"),
    "bleachers": ("stands", "bleachers"),
    "schoolyard": ("schoolyard", "playground"),
    "amusement_arcade": ("arcade", "games arcade"),
    "dance": ("dance hall",),
    "horse_riding": ("riding school", "stables"),
    "firepit": ("fire pit",),
    # office
    "company": ("office", "company office", "business"),
    "government": ("government office", "public office"),
    "lawyer": ("law firm", "lawyer's office"),
    "insurance": ("insurance office",),
    "estate_agent": ("estate agent", "real estate office"),
    "accountant": ("accountant's office",),
    "tax_advisor": ("tax office", "tax advisor"),
    "architect": ("architect's office",),
    "it": ("IT company", "tech office"),
    "ngo": ("charity office", "NGO office"),
    "association": ("club house", "association office"),
    "employment_agency": ("job centre", "employment agency"),
    "financial": ("finance office",),
    "telecommunication": ("telecom office",),
    "notary": ("notary",),
    "coworking": ("coworking space", "shared office"),
    "educational_institution": ("education office",),
    "research": ("research institute",),
    "diplomatic": ("consulate", "embassy"),
    "political_party": ("party office",),
    "newspaper": ("newspaper office",),
    "administrative": ("council offices", "administration building"),
    "religion": ("parish office",),
    # historic
    "memorial": ("memorial", "war memorial", "plaque"),
    "monument": ("monument",),
    "castle": ("castle", "palace"),
    "ruins": ("ruins", "old ruin"),
    "archaeological_site": ("excavation site", "dig site"),
    "wayside_cross": ("roadside cross", "crucifix"),
    "wayside_shrine": ("roadside shrine", "little shrine"),
    "boundary_stone": ("boundary stone", "marker stone"),
    "city_gate": ("city gate", "old gate"),
    "citywalls": ("city walls", "old town wall"),
    "fort": ("fort",),
    "manor": ("manor house", "mansion"),
    "milestone": ("milestone",),
    "plaque": ("plaque", "commemorative plaque"),
    "tomb": ("tomb",),
    "heritage": ("listed building",),
    # railway and public transport
    "station": ("station", "train station"),
    "halt": ("small station", "train stop"),
    "platform": ("platform",),
    "tram_stop": ("tram stop", "streetcar stop"),
    "stop_position": ("stop", "bus stop"),
    "stop_area": ("stop", "transit stop"),
    "level_crossing": ("level crossing", "railway crossing"),
    "rail": ("train tracks", "railway line", "railway tracks"),
    "tram": ("tram tracks", "tram line", "streetcar tracks"),
    "light_rail": ("light rail line", "tram tracks"),
    "subway": ("underground line", "metro line"),
    "subway_entrance": ("subway entrance", "metro entrance", "underground entrance"),
    "narrow_gauge": ("narrow gauge railway",),
    "disused": ("disused railway", "old tracks"),
    "abandoned": ("old railway line", "abandoned tracks"),
    "signal": ("railway signal", "signal"),
    "switch": ("points", "rail switch"),
    "buffer_stop": ("buffer stop", "end of the tracks"),
    # man_made
    "tower": ("tower",),
    "mast": ("mast", "radio mast"),
    "water_tower": ("water tower",),
    "chimney": ("chimney", "smokestack"),
    "bridge": ("bridge",),
    "pier": ("pier", "jetty"),
    "antenna": ("antenna", "aerial"),
    "surveillance": ("CCTV camera", "security camera"),
    "street_cabinet": ("utility box", "street cabinet", "junction box"),
    "manhole": ("manhole cover", "drain cover"),
    "flagpole": ("flagpole", "flag"),
    "silo": ("silo",),
    "storage_tank": ("tank", "storage tank"),
    "works": ("factory", "works"),
    "wastewater_plant": ("sewage works", "treatment plant"),
    "pipeline": ("pipeline",),
    "crane": ("crane",),
    "lighthouse": ("lighthouse",),
    "monitoring_station": ("weather station", "measuring station"),
    "cross": ("cross",),
    "obelisk": ("obelisk",),
    "embankment": ("embankment", "bank"),
    "water_well": ("well", "water pump"),
    "windmill": ("windmill",),
    "utility_pole": ("telegraph pole", "power pole"),
    "pumping_station": ("pumping station",),
    "breakwater": ("breakwater", "sea wall"),
    "groyne": ("groyne",),
    "cooling_tower": ("cooling tower",),
    "observatory": ("observatory",),
    # building
    "house": ("house", "home"),
    "apartments": ("apartment block", "block of flats", "apartment building", "flats"),
    "detached": ("detached house", "house"),
    "semidetached_house": ("semi-detached house", "semi"),
    "terrace": ("terraced houses", "row houses"),
    "bungalow": ("bungalow",),
    "dormitory": ("student halls", "dorm"),
    "garage": ("garage",),
    "garages": ("garages", "lock-up garages"),
    "carport": ("carport",),
    "shed": ("shed", "garden shed"),
    "hut": ("hut", "shack"),
    "cabin": ("cabin",),
    "barn": ("barn",),
    "stable": ("stable",),
    "farm_auxiliary": ("farm building", "outbuilding"),
    "greenhouse": ("greenhouse", "glasshouse"),
    "roof": ("canopy", "roof", "covered area"),
    "warehouse": ("warehouse", "depot"),
    "manufacture": ("factory", "workshop"),
    "church": ("church",),
    "chapel": ("chapel",),
    "cathedral": ("cathedral",),
    "mosque": ("mosque",),
    "synagogue": ("synagogue",),
    "temple": ("temple",),
    "shrine": ("shrine",),
    "public": ("public building",),
    "civic": ("civic building", "public building"),
    "train_station": ("train station", "station building"),
    "transportation": ("transport building", "terminal"),
    "kiosk_building": ("kiosk",),
    "static_caravan": ("caravan", "mobile home"),
    "houseboat": ("houseboat",),
    "boathouse": ("boathouse",),
    "bunker": ("bunker",),
    "mixed_use": ("mixed-use building",),
    "building": ("building",),
    # landuse
    "commercial": ("business district", "commercial area"),
    "retail": ("shopping area", "shops"),
    "industrial": ("industrial area", "industrial estate"),
    "grass": ("grass", "lawn", "patch of grass", "grassy area"),
    "forest": ("woods", "forest", "woodland"),
    "meadow": ("meadow", "field"),
    "farmland": ("farmland", "field", "fields"),
    "farmyard": ("farmyard", "farm"),
    "orchard": ("orchard",),
    "vineyard": ("vineyard",),
    "allotments": ("allotments", "community garden", "garden plots"),
    "cemetery": ("cemetery", "graveyard"),
    "construction": ("building site", "construction site"),
    "brownfield": ("wasteland", "vacant lot", "empty lot"),
    "greenfield": ("empty field", "open land"),
    "recreation_ground": ("playing fields", "recreation ground"),
    "village_green": ("village green", "green"),
    "religious": ("church grounds",),
    "military": ("military area", "army base"),
    "quarry": ("quarry",),
    "landfill": ("landfill", "dump"),
    "basin": ("pond", "basin", "reservoir"),
    "reservoir": ("reservoir", "lake"),
    "flowerbed": ("flower bed", "flowers"),
    "plant_nursery": ("plant nursery", "nursery"),
    "greenhouse_horticulture": ("greenhouses",),
    "education": ("school grounds", "campus"),
    "depot": ("depot", "yard"),
    "port": ("port", "docks"),
    # natural
    "tree": ("tree", "big tree"),
    "tree_row": ("row of trees", "line of trees", "trees"),
    "wood": ("woods", "woodland", "copse"),
    "scrub": ("bushes", "scrub", "shrubs"),
    "shrubbery": ("bushes", "shrubs", "hedge"),
    "grassland": ("grassland", "grass", "open field"),
    "heath": ("heath", "heathland"),
    "water": ("pond", "lake", "water"),
    "wetland": ("marsh", "wetland", "swamp"),
    "beach": ("beach",),
    "sand": ("sand", "sandy area"),
    "bare_rock": ("bare rock", "rocks"),
    "rock": ("rock", "boulder"),
    "stone": ("big stone", "boulder"),
    "cliff": ("cliff", "rock face"),
    "peak": ("hilltop", "peak", "summit"),
    "spring": ("spring",),
    "coastline": ("shore", "coast", "waterfront"),
    "bay": ("bay",),
    "shingle": ("shingle", "pebbles"),
    "scree": ("scree", "loose rocks"),
    # highway
    "footway": ("footpath", "walkway", "pavement", "sidewalk"),
    "path": ("path", "trail", "footpath"),
    "pedestrian": ("pedestrian street", "pedestrian zone", "plaza"),
    "living_street": ("quiet street", "shared street"),
    "cycleway": ("bike path", "cycle path", "bike lane"),
    "bridleway": ("bridle path", "horse trail"),
    "steps": ("steps", "stairs", "staircase"),
    "corridor": ("corridor", "passage"),
    "service": ("service road", "driveway", "alley", "back lane"),
    "primary": ("main road", "main street", "big road"),
    "secondary": ("main road", "through road"),
    "tertiary": ("road", "side road"),
    "unclassified": ("minor road", "small road", "lane"),
    "residential": ("houses", "residential area", "neighbourhood"),
    "motorway": ("motorway", "highway", "freeway"),
    "motorway_link": ("motorway slip road", "on-ramp"),
    "trunk": ("dual carriageway", "expressway"),
    "trunk_link": ("slip road", "ramp"),
    "primary_link": ("slip road", "turn lane"),
    "secondary_link": ("slip road", "link road"),
    "tertiary_link": ("link road",),
    "road": ("road",),
    "crossing": ("crosswalk", "zebra crossing", "pedestrian crossing"),
    "traffic_signals": ("traffic lights", "stoplights", "traffic light"),
    "bus_stop": ("bus stop",),
    "street_lamp": ("street lamp", "lamp post", "street light"),
    "stop": ("stop sign",),
    "give_way": ("give way sign", "yield sign"),
    "turning_circle": ("turning circle", "cul-de-sac end"),
    "turning_loop": ("turning loop",),
    "mini_roundabout": ("mini roundabout", "small roundabout"),
    "speed_camera": ("speed camera",),
    "elevator": ("lift", "elevator"),
    "traffic_calming": ("speed bump", "speed hump"),
    "passing_place": ("passing place", "lay-by"),
    "motorway_junction": ("motorway exit", "junction"),
    "rest_area": ("rest area", "lay-by"),
    "services": ("service station", "motorway services"),
    # waterway
    "river": ("river",),
    "stream": ("stream", "brook", "creek"),
    "canal": ("canal",),
    "ditch": ("ditch",),
    "drain": ("drain", "storm drain"),
    "weir": ("weir",),
    "dam": ("dam",),
    "lock_gate": ("lock", "lock gate"),
    "waterfall": ("waterfall",),
    "riverbank": ("riverbank", "river bank"),
    # barrier
    "fence": ("fence", "railings"),
    "wall": ("wall", "brick wall"),
    "hedge": ("hedge", "hedgerow"),
    "gate": ("gate",),
    "bollard": ("bollard", "post", "bollards"),
    "kerb": ("kerb", "curb"),
    "retaining_wall": ("retaining wall", "wall"),
    "lift_gate": ("barrier", "boom gate", "car park barrier"),
    "entrance": ("gap", "opening", "entrance"),
    "block": ("concrete block", "big block"),
    "cycle_barrier": ("bike barrier",),
    "guard_rail": ("crash barrier", "guard rail"),
    "handrail": ("handrail", "railing"),
    "chain": ("chain",),
    "turnstile": ("turnstile",),
    "stile": ("stile",),
    "city_wall": ("city wall", "old wall"),
    "height_restrictor": ("height barrier",),
    "jersey_barrier": ("concrete barrier",),
    "swing_gate": ("swing gate", "gate"),
    "planter": ("planter", "flower box"),
    "log": ("log",),
    # cycleway
    "lane": ("bike lane", "cycle lane"),
    "shared_lane": ("shared bike lane", "bike lane"),
    "opposite": ("contraflow bike lane",),
    "opposite_lane": ("contraflow cycle lane",),
    "shared_busway": ("bus and bike lane",),
    "separate": ("separate cycle path",),
}

#: Words that depend on the key as well as the value.
KEY_VALUE_WORDS: dict[tuple[str, str], tuple[str, ...]] = {
    ("highway", "residential"): ("street", "road", "side street", "residential street"),
    ("landuse", "residential"): ("houses", "residential area", "housing estate"),
    ("building", "residential"): ("residential building", "block of flats", "houses"),
    ("building", "service"): ("utility building", "service building"),
    ("building", "commercial"): ("commercial building", "office block"),
    ("building", "retail"): ("shop building", "row of shops", "shops"),
    ("building", "industrial"): ("factory", "industrial building", "warehouse"),
    ("building", "office"): ("office building", "office block"),
    ("building", "school"): ("school", "school building"),
    ("building", "university"): ("university building", "lecture hall"),
    ("building", "college"): ("college building",),
    ("building", "kindergarten"): ("nursery", "kindergarten"),
    ("building", "hospital"): ("hospital", "hospital building"),
    ("building", "hotel"): ("hotel",),
    ("building", "parking"): ("parking garage", "multi-storey car park"),
    ("building", "construction"): ("building under construction", "half-built building"),
    ("building", "farm"): ("farmhouse",),
    ("building", "government"): ("government building",),
    ("building", "supermarket"): ("supermarket",),
    ("building", "kiosk"): ("kiosk",),
    ("building", "toilets"): ("toilet block", "public toilets"),
    ("building", "stadium"): ("stadium",),
    ("building", "sports_hall"): ("sports hall",),
    ("building", "tower"): ("tower",),
    ("building", "ruins"): ("ruined building", "ruins"),
    ("building", "garage"): ("garage",),
    ("building", "train_station"): ("train station", "station building"),
    ("landuse", "grass"): ("grass", "lawn", "patch of grass", "grassy verge"),
    ("landuse", "railway"): ("railway land", "train tracks"),
    ("landuse", "garages"): ("garages", "garage yard"),
    ("landuse", "construction"): ("building site", "construction site"),
    ("landuse", "forest"): ("woods", "forest"),
    ("historic", "building"): ("historic building", "old building"),
    ("historic", "church"): ("old church",),
    ("highway", "construction"): ("roadworks", "road under construction"),
    ("highway", "platform"): ("bus platform", "bus stop"),
    ("highway", "track"): ("dirt track", "farm track", "track"),
    ("highway", "service"): ("service road", "driveway", "alley"),
    ("highway", "elevator"): ("lift", "elevator"),
    ("highway", "milestone"): ("milestone",),
    ("leisure", "track"): ("running track", "race track"),
    ("railway", "station"): ("train station", "railway station", "station"),
    ("railway", "platform"): ("train platform", "platform"),
    ("railway", "crossing"): ("railway crossing", "crossing over the tracks"),
    ("railway", "construction"): ("railway works",),
    ("railway", "stop"): ("train stop",),
    ("public_transport", "platform"): ("platform", "bus stop", "tram stop"),
    ("public_transport", "station"): ("station", "transit station"),
    ("cycleway", "lane"): ("bike lane", "cycle lane"),
    ("cycleway", "track"): ("cycle track", "bike path"),
    ("cycleway", "crossing"): ("bike crossing", "cycle crossing"),
    ("barrier", "entrance"): ("gap in the fence", "entrance"),
    ("amenity", "shelter"): ("shelter", "bus shelter"),
    ("healthcare", "pharmacy"): ("chemist", "pharmacy"),
    ("healthcare", "centre"): ("health centre", "medical centre"),
    ("healthcare", "alternative"): ("alternative medicine practice",),
    ("healthcare", "hospital"): ("hospital",),
    ("healthcare", "clinic"): ("clinic", "medical centre"),
    ("shop", "chemist"): ("drugstore", "chemist", "drug store"),
    ("shop", "kiosk"): ("kiosk", "news stand"),
    ("shop", "farm"): ("farm shop",),
    ("shop", "art"): ("art shop",),
    ("shop", "coffee"): ("coffee roaster", "coffee shop"),
    ("tourism", "apartment"): ("holiday apartment", "holiday flat"),
    ("tourism", "information"): ("information board", "tourist information"),
    ("man_made", "tower"): ("tower", "mast"),
    ("natural", "water"): ("pond", "lake", "water"),
}

#: Words for ``<key>=yes`` (labelled with the key) and for an unknown value.
_KEY_WORDS: dict[str, tuple[str, ...]] = {
    "building": ("building",),
    "amenity": ("facility",),
    "shop": ("shop", "store"),
    "tourism": ("tourist spot", "sight"),
    "leisure": ("leisure area",),
    "healthcare": ("clinic", "medical practice"),
    "office": ("office",),
    "historic": ("historic site", "old monument"),
    "railway": ("railway", "train tracks"),
    "public_transport": ("stop", "transit stop"),
    "man_made": ("structure",),
    "landuse": ("area",),
    "natural": ("natural area",),
    "highway": ("road",),
    "waterway": ("stream", "waterway"),
    "barrier": ("barrier",),
    "cycleway": ("bike lane", "cycle path"),
}

#: How an unknown value of a key is read: ``shop=hats`` -> "hats shop".
_KEY_FORMATS: dict[str, str] = {
    "shop": "{} shop",
    "office": "{} office",
    "building": "{} building",
    "healthcare": "{} practice",
}

#: Forms that take plural agreement ("the houses are north of ...").
_PLURAL_FORMS: frozenset[str] = frozenset(
    {
        "houses", "traffic signals", "greenhouse horticulture", "flats", "shops", "fields",
        "stands", "bleachers", "stables", "docks",
        "apartments", "terraced houses", "row houses", "garages", "lock-up garages",
        "allotments", "garden plots", "playing fields", "greenhouses", "woods", "trees",
        "row of trees", "bushes", "shrubs", "flowers", "rocks", "loose rocks", "pebbles",
        "railings", "bollards", "steps", "stairs", "traffic lights", "stoplights",
        "public toilets", "toilets", "recycling bins", "rental bikes", "luggage lockers",
        "train tracks", "railway tracks", "tram tracks", "streetcar tracks", "old tracks",
        "abandoned tracks", "points", "ruins", "city walls", "student halls",
        "council offices", "roadworks", "railway works", "sewage works", "motorway services",
        "movies", "sports fields", "shared bike lanes",
    }
)

#: Forms that read without an article ("some grass", "the grass").
_MASS_FORMS: frozenset[str] = frozenset(
    {
        "grass", "scrub", "farmland", "water", "sand", "woodland", "heathland", "heath",
        "wasteland", "open land", "grassland", "bare rock", "shingle", "scree", "outdoor seating",
        "railway land", "self storage", "mini golf", "crazy golf", "parkland",
    }
)


def everyday_words(
    tag_key: str | None, tag_value: str | None, label: str | None = None
) -> tuple[str, ...]:
    """Everyday forms of a map feature's type, most common first.

    Parameters
    ----------
    tag_key, tag_value
        The tag that gave the node its label (``amenity``, ``parking``). A
        value of ``yes`` or an empty value stands for the key alone.
    label
        The map label, used when the tag is unknown (a generic label such as
        "building" or "tree" still finds its words).

    Returns
    -------
    tuple of str
        At least one form; the plain value (underscores as spaces) when the
        lexicon has no entry.
    """
    key = (tag_key or "").strip().lower()
    # Multi-valued tags ("bar;restaurant") read as their first value, as the labels do.
    value = (tag_value or "").split(";")[0].strip().lower()
    if (key, value) in KEY_VALUE_WORDS:
        return KEY_VALUE_WORDS[(key, value)]
    if value in ("", "yes"):
        if key in _KEY_WORDS:
            return _KEY_WORDS[key]
        value = ""
    if value in VALUE_WORDS:
        return VALUE_WORDS[value]
    if label:
        as_value = label.strip().lower().replace(" ", "_")
        if as_value in VALUE_WORDS:
            return VALUE_WORDS[as_value]
    if value:
        return (_KEY_FORMATS.get(key, "{}").format(value.replace("_", " ")),)
    return ((label or key or "thing").strip(),)


def grammatical_number(phrase: str) -> str:
    """``"pl"``, ``"mass"`` or ``"sg"``: how a type word agrees in a sentence."""
    low = phrase.strip().lower()
    if low in _PLURAL_FORMS:
        return "pl"
    if low in _MASS_FORMS:
        return "mass"
    return "sg"


def is_way_name(tag_key: str | None) -> bool:
    """Whether a named feature of this key is a street or path (gets street-name variants)."""
    return (tag_key or "") in ("highway", "cycleway")


# German street suffixes as people type them: full, without the sharp s, abbreviated.
_STRASSE = re.compile(r"(?i)(stra(?:ß|ss)e|str\.)$")
_STRASSE_WORD = re.compile(r"(?i)\s+(stra(?:ß|ss)e|str\.)$")
_ENGLISH_SUFFIXES: dict[str, tuple[str, ...]] = {
    "Street": ("St", "St.", "street"),
    "Avenue": ("Ave", "Ave.", "avenue"),
    "Road": ("Rd", "Rd.", "road"),
    "Boulevard": ("Blvd", "boulevard"),
    "Drive": ("Dr", "drive"),
    "Lane": ("Ln", "lane"),
    "Place": ("Pl", "place"),
    "Square": ("Sq", "square"),
    "Crescent": ("Cres", "crescent"),
    "Terrace": ("Tce", "terrace"),
    "Court": ("Ct", "court"),
    "Parade": ("Pde",),
    "Highway": ("Hwy",),
}


def street_name_variants(name: str) -> tuple[str, ...]:
    """Spellings of a street name as people write them, the map's own first.

    ``Kaiserstraße`` -> Kaiserstraße, Kaiserstrasse, Kaiserstr., Kaiser Street;
    ``Queen Street West`` -> Queen Street West, Queen St West, Queen street West.
    Names without a known suffix come back alone.
    """
    name = name.strip()
    out = [name]
    m = _STRASSE_WORD.search(name)
    if m:  # "Karl Straße" (separate word)
        stem = name[: m.start()]
        out += [f"{stem} Strasse", f"{stem} Str.", f"{stem} Street", f"{stem}straße"]
    else:
        m = _STRASSE.search(name)
        if m and m.start() > 0:  # "Kaiserstraße" (compound)
            stem = name[: m.start()]
            out += [f"{stem}strasse", f"{stem}str.", f"{stem} Street", f"{stem} Straße"]
    words = name.split(" ")
    for i, word in enumerate(words):
        if i > 0 and word in _ENGLISH_SUFFIXES:
            for alt in _ENGLISH_SUFFIXES[word]:
                out.append(" ".join([*words[:i], alt, *words[i + 1 :]]))
            break
    # Keep order, drop repeats (a stem that already ended oddly can repeat).
    return tuple(dict.fromkeys(v for v in out if v.strip()))
